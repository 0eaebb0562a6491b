//! Output path patterns: the frame tokens farm tools write.
//!
//! `$F` (unpadded), `$F4` (padded to 4, any width), `####` (one digit per `#`) and printf's
//! `%d` / `%04d`. A fractional frame keeps its fraction after the padded whole part
//! (`a.0101.5.exr`).

use std::path::{Path, PathBuf};

/// The output path of `frame` for `pattern`.
pub fn frame_path(pattern: &str, frame: f64) -> String {
    let padded = |width: usize| {
        if frame.fract() == 0.0 {
            format!("{:0width$}", frame as i64)
        } else {
            let whole = format!("{:0width$}", frame.trunc() as i64);
            let frac = format!("{:.3}", frame.fract().abs());
            format!(
                "{whole}{}",
                frac.trim_start_matches('0').trim_end_matches('0')
            )
        }
    };
    let mut out = String::new();
    let mut rest = pattern;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("$F") {
            let digits: String = r.chars().take_while(|c| c.is_ascii_digit()).collect();
            let width = digits.parse().unwrap_or(1);
            out.push_str(&padded(width));
            rest = &r[digits.len()..];
        } else if rest.starts_with('#') {
            let width = rest.chars().take_while(|&c| c == '#').count();
            out.push_str(&padded(width));
            rest = &rest[width..];
        } else if let Some((width, len)) = printf_token(rest) {
            out.push_str(&padded(width));
            rest = &rest[len..];
        } else {
            let c = rest.chars().next().unwrap_or_default();
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// `%d`, `%4d` or `%04d` at the start of `s`: (width, bytes taken).
fn printf_token(s: &str) -> Option<(usize, usize)> {
    let r = s.strip_prefix('%')?;
    let digits: String = r.chars().take_while(|c| c.is_ascii_digit()).collect();
    r[digits.len()..].starts_with('d').then(|| {
        let width = digits.trim_start_matches('0').parse().unwrap_or(1);
        (width, 1 + digits.len() + 1)
    })
}

/// True when `pattern` names the frame (so several frames go to several files).
pub fn has_frame_token(pattern: &str) -> bool {
    pattern.contains("$F")
        || pattern.contains('#')
        || pattern
            .char_indices()
            .any(|(i, c)| c == '%' && printf_token(&pattern[i..]).is_some())
}

/// `NAME.exr` → `NAME.s<S>t<T>.exr`.
pub fn strategy_path(frame: &Path, s: u32, t: u32) -> PathBuf {
    let stem = frame
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = frame
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "exr".into());
    frame.with_file_name(format!("{stem}.s{s}t{t}.{ext}"))
}

/// The folder a pattern writes into, for messages.
pub fn pattern_dir(pattern: &str) -> &Path {
    match Path::new(pattern).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_tokens_expand() {
        assert_eq!(frame_path("a.$F4.exr", 7.0), "a.0007.exr");
        assert_eq!(frame_path("a.####.exr", 101.0), "a.0101.exr");
        assert_eq!(frame_path("a.$F.exr", 12.0), "a.12.exr");
        assert_eq!(frame_path("a_$F2_#.exr", 3.0), "a_03_3.exr");
        assert_eq!(frame_path("a.$F4.exr", 101.5), "a.0101.5.exr");
        assert_eq!(frame_path("a.%04d.exr", 7.0), "a.0007.exr");
        assert_eq!(frame_path("a.%d.exr", 7.0), "a.7.exr");
        assert_eq!(frame_path("a.%3d.exr", 7.0), "a.007.exr");
        assert_eq!(frame_path("100%.exr", 7.0), "100%.exr");
        assert_eq!(frame_path("still.exr", 1.0), "still.exr");
        assert!(has_frame_token("x.####.exr") && has_frame_token("x.%04d.exr"));
        assert!(!has_frame_token("x.exr") && !has_frame_token("100%.exr"));
        assert_eq!(
            strategy_path(Path::new("out/a.0001.exr"), 1, 2),
            PathBuf::from("out/a.0001.s1t2.exr")
        );
    }
}
