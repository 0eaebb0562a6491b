//! UsdPreviewSurface materials against UsdShade: every input's value-producing attribute
//! (`UsdShadeUtils::GetValueProducingAttributes`, so material interface inputs resolve), each
//! UsdUVTexture's parameters with the spec's defaults where unauthored, and primvar readers.

use serde_json::Value;

use renderer::scene::{Input, MaterialDesc, TextureDesc, Wrap};

use crate::util::{assert_close, expected, flatten_fixture};

/// UsdPreviewSurface inputs that `SceneDesc` does not carry: `displacement`, and `occlusion`
/// (meaningless to a path tracer).
const NOT_CARRIED: [&str; 2] = ["displacement", "occlusion"];

fn floats(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap() as f32).collect(),
        x => vec![x.as_f64().unwrap() as f32],
    }
}

fn assert_floats(ours: &[f32], theirs: &[f32], what: &str) {
    assert_eq!(ours.len(), theirs.len(), "{what}");
    for (a, b) in ours.iter().zip(theirs) {
        assert_close(
            *a as f64,
            *b as f64,
            1e-6,
            &format!("{what} {ours:?} vs {theirs:?}"),
        );
    }
}

fn wrap(token: &str) -> Wrap {
    match token {
        "clamp" => Wrap::Clamp,
        "repeat" => Wrap::Repeat,
        "mirror" => Wrap::Mirror,
        // `black`, and the default `useMetadata` for files without wrap metadata.
        _ => Wrap::Black,
    }
}

/// A UsdUVTexture read against pxr's authored inputs, the spec's defaults elsewhere.
fn check_texture(t: &TextureDesc, e: &Value, what: &str) {
    assert_eq!(e["source"], "UsdUVTexture", "{what}");
    let inputs = &e["inputs"];
    let param = |name: &str, default: &[f32]| -> Vec<f32> {
        inputs.get(name).map_or_else(|| default.to_vec(), floats)
    };
    let token = |name: &str, default: &'static str| -> String {
        inputs
            .get(name)
            .map_or(default, |v| v.as_str().unwrap())
            .to_string()
    };
    assert_eq!(
        t.file,
        inputs["file"]["resolved"].as_str().unwrap(),
        "{what}: file"
    );
    assert_eq!(t.channel, e["output"].as_str().unwrap(), "{what}: output");
    assert_eq!(
        t.wrap_s,
        wrap(&token("wrapS", "useMetadata")),
        "{what}: wrapS"
    );
    assert_eq!(
        t.wrap_t,
        wrap(&token("wrapT", "useMetadata")),
        "{what}: wrapT"
    );
    assert_floats(
        &t.scale,
        &param("scale", &[1.0; 4]),
        &format!("{what}: scale"),
    );
    assert_floats(&t.bias, &param("bias", &[0.0; 4]), &format!("{what}: bias"));
    assert_floats(
        &t.fallback,
        &param("fallback", &[0.0, 0.0, 0.0, 1.0]),
        &format!("{what}: fallback"),
    );
    assert_eq!(
        t.source_color_space,
        token("sourceColorSpace", "auto"),
        "{what}: sourceColorSpace"
    );
    assert_eq!(
        t.st_primvar,
        inputs["st"]["varname"].as_str().unwrap(),
        "{what}: st primvar"
    );
}

fn check_input<const N: usize>(ours: &Input<[f32; N]>, e: &Value, what: &str) {
    match ours {
        Input::Constant(v) => assert_floats(v, &floats(&e["value"]), what),
        Input::Texture(t) => check_texture(t, e, what),
        Input::Primvar { name, fallback } => {
            assert!(
                e["source"]
                    .as_str()
                    .unwrap()
                    .starts_with("UsdPrimvarReader"),
                "{what}: {e}"
            );
            assert_eq!(
                name,
                e["inputs"]["varname"].as_str().unwrap(),
                "{what}: varname"
            );
            assert_floats(
                fallback,
                &floats(&e["inputs"]["fallback"]),
                &format!("{what}: fallback"),
            );
        }
    }
    // A connected input must not have been read as a constant, nor the reverse.
    assert_eq!(
        matches!(ours, Input::Constant(_)),
        e.get("value").is_some(),
        "{what}: Reel {ours:?} vs pxr {e}"
    );
}

fn scalar(i: &Input<f32>) -> Input<[f32; 1]> {
    match i {
        Input::Constant(v) => Input::Constant([*v]),
        Input::Texture(t) => Input::Texture(t.clone()),
        Input::Primvar { name, fallback } => Input::Primvar {
            name: name.clone(),
            fallback: [*fallback],
        },
    }
}

fn check_material(m: &MaterialDesc, inputs: &Value) {
    for (name, e) in inputs.as_object().unwrap() {
        let what = format!("{}.inputs:{name}", m.path);
        match name.as_str() {
            "diffuseColor" => check_input(&m.diffuse_color, e, &what),
            "emissiveColor" => check_input(&m.emissive_color, e, &what),
            "specularColor" => check_input(&m.specular_color, e, &what),
            "metallic" => check_input(&scalar(&m.metallic), e, &what),
            "roughness" => check_input(&scalar(&m.roughness), e, &what),
            "clearcoat" => check_input(&scalar(&m.clearcoat), e, &what),
            "clearcoatRoughness" => check_input(&scalar(&m.clearcoat_roughness), e, &what),
            "opacity" => check_input(&scalar(&m.opacity), e, &what),
            "useSpecularWorkflow" => {
                assert_eq!(
                    m.use_specular_workflow,
                    e["value"].as_f64() != Some(0.0),
                    "{what}"
                )
            }
            "ior" => assert_close(m.ior as f64, e["value"].as_f64().unwrap(), 1e-6, &what),
            "opacityThreshold" => assert_close(
                m.opacity_threshold as f64,
                e["value"].as_f64().unwrap(),
                1e-6,
                &what,
            ),
            // Reel carries a connected normal map; a constant tangent-space normal is not
            // carried (`MaterialDesc::normal` is the normal map, if connected).
            "normal" => match &m.normal {
                Some(t) => check_texture(t, e, &what),
                None => assert!(e.get("value").is_some(), "{what}: normal map lost: {e}"),
            },
            n if NOT_CARRIED.contains(&n) => {}
            other => panic!("{what}: the test does not know input {other}"),
        }
    }
}

#[test]
fn preview_surface_inputs_and_uv_textures_match_usdshade() {
    let exp = expected("materials");
    let desc = flatten_fixture("materials", "1");
    let mats = exp["materials"].as_object().unwrap();
    assert_eq!(desc.materials.len(), mats.len());
    for (path, inputs) in mats {
        let m = desc
            .materials
            .iter()
            .find(|m| &m.path == path)
            .unwrap_or_else(|| panic!("no material {path}"));
        check_material(m, inputs);
    }
    let textured = desc
        .materials
        .iter()
        .find(|m| m.path.ends_with("Textured"))
        .unwrap();
    assert!(textured.normal.is_some(), "the normal map is carried");
    // Opacity is carried as authored and rendered (a dielectric blend without a threshold, a
    // cut-out mask with one, as the textured material has): no warning about either.
    let warnings = renderer::world::Scene::new(desc.clone())
        .warnings
        .join("\n");
    assert!(!warnings.contains("opacity"), "{warnings}");
    let constants = desc
        .materials
        .iter()
        .find(|m| m.path.ends_with("Constants"))
        .unwrap();
    assert_eq!(constants.opacity_threshold, 0.0);
    assert!((textured.opacity_threshold - 0.3).abs() < 1e-6);
}
