//! `reel render` and `reel demo`: frames on disk, read back by the reference OpenEXR library.

use std::path::Path;

use crate::util::*;

/// Reads an EXR with PyPI `OpenEXR` and returns (width, height, channel names, header frame,
/// fps, mean RGB, min and max alpha, all finite).
fn read_exr(path: &Path) -> serde_json::Value {
    let script = r#"
import json, sys, numpy as np, OpenEXR
f = OpenEXR.File(sys.argv[1])
p = f.parts[0]
ch = p.channels
px = np.concatenate([c.pixels.reshape(c.pixels.shape[0], c.pixels.shape[1], -1) for c in ch.values()], axis=-1).astype(np.float64)
h = p.header
fps = h.get("framesPerSecond")
print(json.dumps({
    "width": int(px.shape[1]), "height": int(px.shape[0]),
    "channels": sorted(ch.keys()),
    "types": sorted({str(c.pixels.dtype) for c in ch.values()}),
    "frame": float(h["frame"]),
    "fps": float(fps[0]) / float(fps[1]) if isinstance(fps, tuple) else float(fps),
    "compression": str(h["compression"]),
    "mean": float(px[..., :3].mean()),
    "alpha": [float(px[..., 3].min()), float(px[..., 3].max())],
    "finite": bool(np.isfinite(px).all()),
}))
"#;
    python_json(&["-c".as_ref(), script.as_ref(), path.as_ref()])
}

#[test]
fn demo_renders_every_frame_to_exr() {
    let dir = tempfile::tempdir().unwrap();
    let out = reel(&[
        "demo".as_ref(),
        "-o".as_ref(),
        dir.path().as_os_str(),
        "--res".as_ref(),
        "32".as_ref(),
        "18".as_ref(),
        "--samples".as_ref(),
        "2".as_ref(),
    ])
    .success();
    assert!(
        out.contains("/World/Camera") && out.contains("RectLight"),
        "{out}"
    );
    for f in 1..=24 {
        assert!(
            dir.path().join(format!("demo.{f:04}.exr")).exists(),
            "frame {f}"
        );
    }
    let info = read_exr(&dir.path().join("demo.0012.exr"));
    assert_eq!(info["width"], 32);
    assert_eq!(info["height"], 18);
    // The demo's RenderProduct asks for the beauty and an albedo RenderVar.
    assert_eq!(info["channels"], serde_json::json!(["RGBA", "albedo"]));
    assert_eq!(info["types"], serde_json::json!(["float16"]));
    assert_eq!(info["frame"], 12.0);
    assert_eq!(info["fps"], 24.0);
    assert!(
        info["compression"].as_str().unwrap().contains("ZIP"),
        "{info}"
    );
    assert_eq!(info["finite"], true);
    // The ball, floor and sky are lit: a plausible mean, and the sky is transparent.
    let mean = info["mean"].as_f64().unwrap();
    assert!(mean > 0.05 && mean < 5.0, "{info}");
    assert_eq!(info["alpha"][0], 0.0);
    assert_eq!(info["alpha"][1], 1.0);
}

#[test]
fn render_writes_the_frames_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let pattern = dir.path().join("out/shot.$F4.exr");
    let shot = root().join("pipeline/demo/shot.usda");
    let err = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        pattern.as_os_str(),
        "--frames".as_ref(),
        "3:4".as_ref(),
        "--res".as_ref(),
        "16".as_ref(),
        "9".as_ref(),
        "--samples".as_ref(),
        "1".as_ref(),
        "--integrator".as_ref(),
        "pt".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
    ]);
    err.success();
    // Per-strategy debug images next to the frame.
    let debug = dir.path().join("debug/d.exr");
    reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        debug.as_os_str(),
        "--frames".as_ref(),
        "5".as_ref(),
        "--res".as_ref(),
        "8".as_ref(),
        "8".as_ref(),
        "--samples".as_ref(),
        "1".as_ref(),
        "--strategy-images".as_ref(),
    ])
    .success();
    assert!(dir.path().join("debug/d.s0t2.exr").exists());
    assert!(dir.path().join("debug/d.s2t1.exr").exists());
    let names: Vec<String> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, ["shot.0003.exr", "shot.0004.exr"]);
}

#[test]
fn render_flags_are_checked() {
    let shot = root().join("pipeline/demo/shot.usda");
    let dir = tempfile::tempdir().unwrap();
    let one_file = dir.path().join("still.exr");
    let err = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        one_file.as_os_str(),
        "--frames".as_ref(),
        "1:2".as_ref(),
    ])
    .failure();
    assert!(err.contains("$F4") && err.contains("2 frames"), "{err}");
    let err = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        one_file.as_os_str(),
        "--integrator".as_ref(),
        "mlt".as_ref(),
    ]);
    assert_eq!(err.output.status.code(), Some(2));
    let text = err.stderr();
    assert!(text.contains("bdpt") && text.contains("pt"), "{text}");
    let err = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        one_file.as_os_str(),
        "--samples".as_ref(),
        "0".as_ref(),
    ])
    .failure();
    assert!(err.contains("--samples"), "{err}");
    assert!(!one_file.exists());
}

#[test]
fn aovs_land_in_named_typed_layers() {
    let dir = tempfile::tempdir().unwrap();
    let shot = root().join("pipeline/demo/shot.usda");
    let out = dir.path().join("a.####.exr");
    let mut args: Vec<std::ffi::OsString> = vec![
        "render".into(),
        shot.clone().into(),
        "-o".into(),
        out.clone().into(),
        "--frames".into(),
        "6:7".into(),
        "--res".into(),
        "40".into(),
        "24".into(),
        "--samples".into(),
        "1".into(),
        "--compression".into(),
        "piz".into(),
    ];
    for a in [
        "albedo",
        "N",
        "P",
        "Z",
        "motion",
        "primId",
        "materialId",
        "emission",
    ] {
        args.push("--aov".into());
        args.push(a.into());
    }
    reel(&args).success();
    let script = r#"
import json, sys, numpy as np, OpenEXR
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {k: v.pixels for k, v in p.channels.items()}
h = p.header
w2c = np.array(h["worldToCamera"], dtype=np.float64)
P = np.stack([ch["P.X"], ch["P.Y"], ch["P.Z"], np.ones_like(ch["P.X"])], -1).astype(np.float64)
cam = P @ w2c  # row vectors
Z = ch["Z"].astype(np.float64)
hit = np.isfinite(Z) & (ch["A"] == 1)
n = np.sqrt(ch["N.X"].astype(np.float64) ** 2 + ch["N.Y"] ** 2 + ch["N.Z"] ** 2)
print(json.dumps({
    "channels": sorted(ch),
    "types": {k: str(v.dtype) for k, v in ch.items()},
    "compression": str(h["compression"]),
    "fps": int(h["framesPerSecond"]) if not isinstance(h["framesPerSecond"], tuple) else h["framesPerSecond"][0],
    "frame": float(h["frame"]),
    "chromaticities": [float(x) for x in h["chromaticities"]],
    "samples": h["reel/samples"],
    "depth_error": float(np.median(np.abs(-cam[..., 2][hit] - Z[hit]))),
    "hits": int(hit.sum()),
    "normal_length": float(np.median(n[hit])),
    "ids": sorted({int(x) for x in np.unique(ch["primId"])}),
    "motion": float(np.abs(ch["motion.X"]).max()),
}))
"#;
    let info: serde_json::Value = python_json(&[
        "-c".as_ref(),
        script.as_ref(),
        dir.path().join("a.0006.exr").as_ref(),
    ]);
    let expected = [
        "A",
        "B",
        "G",
        "N.X",
        "N.Y",
        "N.Z",
        "P.X",
        "P.Y",
        "P.Z",
        "R",
        "Z",
        "albedo.B",
        "albedo.G",
        "albedo.R",
        "emission.B",
        "emission.G",
        "emission.R",
        "materialId",
        "motion.X",
        "motion.Y",
        "primId",
    ];
    assert_eq!(info["channels"], serde_json::json!(expected));
    for c in ["R", "A", "albedo.R", "emission.G"] {
        assert_eq!(info["types"][c], "float16", "{c}");
    }
    for c in ["N.X", "P.Z", "Z", "primId", "motion.Y"] {
        assert_eq!(info["types"][c], "float32", "{c}");
    }
    assert!(
        info["compression"].as_str().unwrap().contains("PIZ"),
        "{info}"
    );
    assert_eq!(info["frame"], 6.0);
    assert_eq!(info["samples"], "1");
    let chroma: Vec<f64> = serde_json::from_value(info["chromaticities"].clone()).unwrap();
    assert!((chroma[0] - 0.64).abs() < 1e-6 && (chroma[7] - 0.329).abs() < 1e-6);
    // Depth is the distance along the view axis of P, through the header's worldToCamera (one
    // sample per pixel, so both come from the same ray).
    assert!(info["hits"].as_u64().unwrap() > 200, "{info}");
    assert!(info["depth_error"].as_f64().unwrap() < 1e-3, "{info}");
    assert!(
        (info["normal_length"].as_f64().unwrap() - 1.0).abs() < 1e-3,
        "{info}"
    );
    // Background −1 and the floor's and ball's instance ids; the camera dollies, so things move.
    assert_eq!(info["ids"], serde_json::json!([-1, 0, 1]));
    assert!(info["motion"].as_f64().unwrap() > 0.1, "{info}");

    // OpenImageIO, an independent reader, sees the same channels, types and header.
    let oiio = r#"
import json, sys, numpy as np, OpenImageIO as oiio
inp = oiio.ImageInput.open(sys.argv[1])
s = inp.spec()
px = inp.read_image("float")
print(json.dumps({
    "size": [s.width, s.height],
    "channels": sorted(s.channelnames),
    "formats": {n: str(f) for n, f in zip(s.channelnames, s.channelformats)},
    "fps": list(s.getattribute("framesPerSecond")),
    "w2c": list(s.getattribute("worldToCamera")),
    "finite_rgb": bool(np.isfinite(px[..., :4]).all()),
}))
"#;
    let o: serde_json::Value = python_json(&[
        "-c".as_ref(),
        oiio.as_ref(),
        dir.path().join("a.0006.exr").as_ref(),
    ]);
    assert_eq!(o["size"], serde_json::json!([40, 24]));
    assert_eq!(o["channels"], serde_json::json!(expected));
    assert_eq!(o["formats"]["R"], "half");
    assert_eq!(o["formats"]["P.X"], "float");
    assert_eq!(o["fps"], serde_json::json!([24, 1]));
    assert_eq!(o["w2c"].as_array().unwrap().len(), 16);
    assert_eq!(o["finite_rgb"], true);
}

#[test]
fn unknown_aov_lists_the_valid_names() {
    let shot = root().join("pipeline/demo/shot.usda");
    let run = reel(&[
        "render".as_ref(),
        shot.as_os_str(),
        "-o".as_ref(),
        "x.exr".as_ref(),
        "--aov".as_ref(),
        "Nz".as_ref(),
    ]);
    // A usage error (exit 2) that names the flag and lists every valid AOV.
    assert_eq!(run.output.status.code(), Some(2));
    let err = run.stderr();
    assert!(err.contains("Nz") && err.contains("--aov"), "{err}");
    for name in renderer::aov::Aov::ALL.map(renderer::aov::Aov::name) {
        assert!(err.contains(name), "{name} missing from: {err}");
    }
}

#[test]
fn cryptomatte_manifest_decodes_and_mattes_sum_to_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let shot = root().join("pipeline/demo/shot.usda");
    for spp in ["1", "4"] {
        let out = dir.path().join(format!("c{spp}.exr"));
        reel(&[
            "render".as_ref(),
            shot.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--frames".as_ref(),
            "10".as_ref(),
            "--res".as_ref(),
            "48".as_ref(),
            "27".as_ref(),
            "--samples".as_ref(),
            spp.as_ref(),
            "--aov".as_ref(),
            "CryptoObject".as_ref(),
            "--aov".as_ref(),
            "CryptoMaterial".as_ref(),
            "--aov".as_ref(),
            "primId".as_ref(),
        ])
        .success();
    }
    // An independent MurmurHash3 in Python checks the manifest's ids.
    let script = r#"
import json, struct, sys, numpy as np, OpenEXR

def mmh3(data):
    c1, c2, h, n = 0xcc9e2d51, 0x1b873593, 0, len(data)
    rot = lambda x, r: ((x << r) | (x >> (32 - r))) & 0xffffffff
    for i in range(0, n - n % 4, 4):
        k = int.from_bytes(data[i:i + 4], "little")
        k = rot((k * c1) & 0xffffffff, 15) * c2 & 0xffffffff
        h = (rot(h ^ k, 13) * 5 + 0xe6546b64) & 0xffffffff
    tail = data[n - n % 4:]
    if tail:
        k = int.from_bytes(tail, "little")
        h ^= rot((k * c1) & 0xffffffff, 15) * c2 & 0xffffffff
    h ^= n
    h ^= h >> 16; h = h * 0x85ebca6b & 0xffffffff
    h ^= h >> 13; h = h * 0xc2b2ae35 & 0xffffffff
    return h ^ (h >> 16)

def to_float(h):
    e = (h >> 23) & 0xff
    if e in (0, 255):
        h ^= 1 << 23
    return struct.unpack("<f", struct.pack("<I", h))[0]

out = {}
for spp in ("1", "4"):
    p = OpenEXR.File(sys.argv[1] + f"/c{spp}.exr", separate_channels=True).parts[0]
    ch = {k: v.pixels for k, v in p.channels.items()}
    h = p.header
    metas = {}
    for k, v in h.items():
        if k.startswith("cryptomatte/"):
            _, key, field = k.split("/")
            metas.setdefault(key, {})[field] = v
    layers = {m["name"]: m for m in metas.values()}
    obj = layers["CryptoObject"]
    assert obj["hash"] == "MurmurHash3_32" and obj["conversion"] == "uint32_to_float32"
    manifest = json.loads(obj["manifest"])
    for name, hexid in manifest.items():
        assert int(hexid, 16) == struct.unpack("<I", struct.pack("<f", to_float(mmh3(name.encode()))))[0], name
    key_ok = all(key == format(mmh3(m["name"].encode()), "08x")[:7] for key, m in metas.items())
    ball = to_float(mmh3(b"/World/Ball/Geom"))
    matte = np.zeros_like(ch["A"], dtype=np.float64)
    total = np.zeros_like(matte)
    for layer in range(3):
        for idc, cov in (("R", "G"), ("B", "A")):
            ids = ch[f"CryptoObject{layer:02d}.{idc}"]
            c = ch[f"CryptoObject{layer:02d}.{cov}"].astype(np.float64)
            matte += np.where(ids == ball, c, 0.0)
            total += c
    alpha = ch["A"].astype(np.float64)
    res = {
        "layers": sorted(layers),
        "names": sorted(manifest),
        "key_ok": key_ok,
        "coverage_error": float(np.abs(total - alpha).max()),
        "ball_pixels": float(matte.sum()),
    }
    if spp == "1":
        prim = ch["primId"]
        ball_ids = sorted({float(x) for x in np.unique(prim[matte > 0.5])})
        res["ball_ids"] = ball_ids
        res["exact"] = bool(np.array_equal(matte > 0.5, prim == ball_ids[0])) if ball_ids else False
    out[spp] = res
print(json.dumps(out))
"#;
    let info: serde_json::Value =
        python_json(&["-c".as_ref(), script.as_ref(), dir.path().as_ref()]);
    for spp in ["1", "4"] {
        let r = &info[spp];
        assert_eq!(
            r["layers"],
            serde_json::json!(["CryptoMaterial", "CryptoObject"]),
            "{info}"
        );
        assert_eq!(
            r["names"],
            serde_json::json!(["/World/Ball/Geom", "/World/Floor"]),
            "{info}"
        );
        assert_eq!(r["key_ok"], true, "{info}");
        // Each pixel's ranks add up to its coverage (alpha): nothing lost, nothing blended.
        assert!(r["coverage_error"].as_f64().unwrap() < 1e-3, "{info}");
        assert!(r["ball_pixels"].as_f64().unwrap() > 5.0, "{info}");
    }
    // At one sample per pixel the ball's matte is exactly the pixels whose primId is the ball's.
    assert_eq!(info["1"]["exact"], true, "{info}");
    assert_eq!(info["1"]["ball_ids"].as_array().unwrap().len(), 1, "{info}");
    // With more samples the edges are fractional but the total is about the same.
    let (a, b) = (
        info["1"]["ball_pixels"].as_f64().unwrap(),
        info["4"]["ball_pixels"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 0.35 * a, "{a} vs {b}");
}

#[test]
fn exr_values_match_the_film_through_openexr() {
    use renderer::aov::Aov;
    use renderer::integrator::{IntegratorKind, RenderSettings, render_frame_with_aovs};
    use renderer::output::{FrameMeta, write_frame};
    use renderer::world::{FrameOptions, Scene};

    // Render a small frame in-process, write it, and hand the film's values to the reference
    // OpenEXR library to compare with what it reads.
    let mut d = renderer::scenes::cornell_box(true);
    d.render.resolution = [12, 8];
    let scene = Scene::new(d);
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [12, 8],
        },
    );
    let aovs = [
        Aov::Albedo,
        Aov::N,
        Aov::Z,
        Aov::DiffuseDirect,
        Aov::CryptoObject,
    ];
    let settings = RenderSettings {
        spp: 4,
        integrator: IntegratorKind::Pt,
        ..RenderSettings::default()
    };
    let img = render_frame_with_aovs(&frame, None, &settings, &aovs, &|_, _| {});
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("film.exr");
    let meta = FrameMeta {
        frame: 1.0,
        fps: 24.0,
        ..FrameMeta::default()
    };
    write_frame(&path, &img.film, Some(&img.aovs), &meta).unwrap();
    let n = 12 * 8;
    let beauty: Vec<[f32; 4]> = (0..n)
        .map(|i| {
            let c = img.film.pixel(i);
            [c.x, c.y, c.z, img.film.alpha(i)]
        })
        .collect();
    let aov = |k: usize| -> Vec<[f32; 3]> { (0..n).map(|i| img.aovs.pixel(k, i)).collect() };
    let expected = serde_json::json!({
        "beauty": beauty,
        "albedo": aov(0),
        "N": aov(1),
        "Z": aov(2).iter().map(|v| if v[0].is_finite() { v[0] } else { -1.0 }).collect::<Vec<_>>(),
        "diffuse_direct": aov(3),
    });
    let json = dir.path().join("expected.json");
    std::fs::write(&json, expected.to_string()).unwrap();
    let script = r#"
import json, sys, numpy as np, OpenEXR
e = json.load(open(sys.argv[2]))
p = OpenEXR.File(sys.argv[1], separate_channels=True).parts[0]
ch = {k: v.pixels.reshape(-1) for k, v in p.channels.items()}
h = p.header
def close(a, b, rel):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-3)))
b = np.array(e["beauty"])
z = ch["Z"].astype(np.float64)
print(json.dumps({
    "windows": [h["dataWindow"][0].tolist(), h["dataWindow"][1].tolist(), h["displayWindow"][1].tolist()],
    "beauty": max(close(ch[c], b[:, i], 1) for i, c in enumerate("RGBA")),
    "albedo": max(close(ch["albedo." + c], np.array(e["albedo"])[:, i], 1) for i, c in enumerate("RGB")),
    "N": max(close(ch["N." + c], np.array(e["N"])[:, i], 1) for i, c in enumerate("XYZ")),
    "Z": close(np.where(np.isfinite(z), z, -1.0), e["Z"], 1),
    "diffuse_direct": max(close(ch["diffuse_direct." + c], np.array(e["diffuse_direct"])[:, i], 1) for i, c in enumerate("RGB")),
    "crypto_layers": sorted(k for k in ch if k.startswith("CryptoObject")),
}))
"#;
    let r: serde_json::Value =
        python_json(&["-c".as_ref(), script.as_ref(), path.as_ref(), json.as_ref()]);
    assert_eq!(
        r["windows"],
        serde_json::json!([[0, 0], [11, 7], [11, 7]]),
        "{r}"
    );
    // Half channels round to 11 bits of mantissa; float channels are exact.
    for (k, tol) in [
        ("beauty", 1e-3),
        ("albedo", 1e-3),
        ("diffuse_direct", 1e-3),
        ("N", 1e-6),
        ("Z", 1e-6),
    ] {
        assert!(
            r[k].as_f64().unwrap() <= tol,
            "{k}: relative error {} ({r})",
            r[k]
        );
    }
    assert_eq!(r["crypto_layers"].as_array().unwrap().len(), 12, "{r}");
}
