//! The bridge's content against pxr's own values, read from the flattened `.reel` file:
//! per-instance PointInstancer transforms and masks (`ComputeInstanceTransformsAtTime`,
//! `ComputeMaskAtTime`), UsdLux lights (`UsdLuxLightAPI` attributes, the shape schemas,
//! `ComputeLocalToWorldTransform`, `UsdLuxBlackbodyTemperatureAsRgb`) and camera optics
//! (`UsdGeomCamera::GetCamera`) at several frames and shutter samples, each converted with
//! Reel's documented conventions (Y-up metres, `C · M · S⁻¹` frames, lens values in mm).

use serde_json::Value;

use renderer::scene::{Animated, LightShape, Projection};

use crate::util::{assert_close, assert_matrix, expected, flatten_fixture, sample_of};

fn frames(exp: &Value) -> Vec<f64> {
    serde_json::from_value(exp["frames"].clone()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn vec3(v: &Value) -> [f64; 3] {
    serde_json::from_value(v.clone()).unwrap()
}

#[test]
fn point_instancer_transforms_and_invisible_ids_match_pxr() {
    let exp = expected("instancer_anim");
    let desc = flatten_fixture("instancer_anim", "1:4,2.5");
    let times = frames(&exp);
    for (path, e) in exp["instancers"].as_object().unwrap() {
        let inst = desc
            .instancers
            .iter()
            .find(|i| &i.path == path)
            .unwrap_or_else(|| panic!("no instancer {path}"));
        let protos: Vec<String> = inst.prototypes.iter().map(|p| p.path.clone()).collect();
        let theirs: Vec<String> = serde_json::from_value(e["prototypes"].clone()).unwrap();
        assert_eq!(protos, theirs, "{path}: prototypes");
        let indices: Vec<u32> = serde_json::from_value(e["proto_indices"].clone()).unwrap();
        assert_eq!(inst.proto_indices, indices, "{path}: protoIndices");
        let parts = &e["parts"];
        let n_parts: usize = inst.prototypes.iter().map(|p| p.parts.len()).sum();
        assert_eq!(
            n_parts,
            parts.as_object().unwrap().len(),
            "{path}: prototype parts"
        );

        for (k, &t) in times.iter().enumerate() {
            let s = sample_of(&desc, t);
            let at = format!("{path} frame {t}");
            let theirs = &e["samples"][k];
            // Every instance, mask ignored: world from prototype (IncludeProtoXform).
            let ours = inst.transforms.at(s);
            let all = theirs["all"].as_array().unwrap();
            assert_eq!(ours.len(), all.len(), "{at}: instance count");
            for (i, (m, e)) in ours.iter().zip(all).enumerate() {
                assert_matrix(m, e, &format!("{at}: instance {i}"));
            }
            // invisibleIds and inactiveIds: pxr's mask, and the instances ApplyMask keeps.
            let visible = inst.visible.at(s);
            let mask: Vec<bool> = serde_json::from_value(theirs["mask"].clone()).unwrap();
            assert_eq!(visible, &mask, "{at}: visibility mask");
            let shown: Vec<_> = ours.iter().zip(visible).filter(|(_, v)| **v).collect();
            let kept = theirs["visible"].as_array().unwrap();
            assert_eq!(shown.len(), kept.len(), "{at}: visible instances");
            for (i, ((m, _), e)) in shown.iter().zip(kept).enumerate() {
                assert_matrix(m, e, &format!("{at}: visible instance #{i}"));
            }
            // Prototype parts, relative to their prototype's root.
            for proto in &inst.prototypes {
                for part in &proto.parts {
                    let mesh = &desc.meshes[part.mesh as usize].path;
                    assert_matrix(
                        part.transform.at(s),
                        &parts[mesh.as_str()][k],
                        &format!("{at}: part {mesh}"),
                    );
                }
            }
        }
    }
    // The fixture's premise: the mask changes over the shot (1, 2, 0 and 2 ids hidden, plus
    // the inactive one).
    let hidden: Vec<usize> = (0..4)
        .map(|k| {
            let mask = &exp["instancers"]["/World/Mover/Scatter"]["samples"][k]["mask"];
            mask.as_array()
                .unwrap()
                .iter()
                .filter(|v| *v == false)
                .count()
        })
        .collect();
    assert_eq!(hidden, [2, 3, 1, 3]);
}

#[test]
fn lights_match_usdlux_on_an_animated_z_up_centimetre_stage() {
    let exp = expected("lights");
    let desc = flatten_fixture("lights", "1:4,2.5");
    let mpu = f(&exp["meters_per_unit"]);
    let lights = exp["lights"].as_object().unwrap();
    assert_eq!(desc.lights.len(), lights.len());
    for (path, e) in lights {
        let light = desc
            .lights
            .iter()
            .find(|l| &l.path == path)
            .unwrap_or_else(|| panic!("no light {path}"));
        assert_eq!(light.shape.type_name(), e["type"], "{path}");
        for (k, &t) in frames(&exp).iter().enumerate() {
            let s = sample_of(&desc, t);
            let v = &e["frames"][k];
            let at = |what: &str| format!("{path} frame {t}: {what}");
            let em = light.emission.at(s);
            assert_close(
                em.intensity as f64,
                f(&v["intensity"]),
                1e-6,
                &at("intensity"),
            );
            assert_close(em.exposure as f64, f(&v["exposure"]), 1e-6, &at("exposure"));
            assert_close(em.diffuse as f64, f(&v["diffuse"]), 1e-6, &at("diffuse"));
            assert_close(em.specular as f64, f(&v["specular"]), 1e-6, &at("specular"));
            let color = vec3(&v["color"]);
            for (ours, theirs) in em.color.iter().zip(color) {
                assert_close(*ours as f64, theirs, 1e-6, &at("color"));
            }
            let enabled = v["enableColorTemperature"].as_bool().unwrap();
            assert_eq!(
                em.color_temperature.is_some(),
                enabled,
                "{}",
                at("enableColorTemperature")
            );
            let temperature = f(&v["colorTemperature"]);
            if let Some(kelvin) = em.color_temperature {
                assert_close(kelvin as f64, temperature, 1e-6, &at("colorTemperature"));
            }
            // UsdLux's radiance scale, intensity · 2^exposure · color (· black body), with pxr's
            // own black body (its table and Reel's CIE integral agree to ~1% in 2500–10000 K).
            let body = if enabled {
                vec3(&v["blackbody"])
            } else {
                [1.0; 3]
            };
            let ours = renderer::light::usdlux_radiance(em);
            for c in 0..3 {
                let theirs = f(&v["intensity"]) * f(&v["exposure"]).exp2() * color[c] * body[c];
                assert_close(ours[c] as f64, theirs, 0.02, &at("radiance"));
            }
            // Reel's normalize is static: pxr's value at every frame.
            assert_eq!(
                light.normalize,
                v["normalize"].as_bool().unwrap(),
                "{}",
                at("normalize")
            );
            assert_matrix(
                light.transform.at(s),
                &v["world_from_light"],
                &at("world from light"),
            );
            let len = |key: &str| f(&v[key]) * mpu;
            match &light.shape {
                LightShape::Rect { width, height, .. } => {
                    assert_close(*width as f64, len("width"), 1e-6, &at("width (m)"));
                    assert_close(*height as f64, len("height"), 1e-6, &at("height (m)"));
                }
                LightShape::Disk { radius } => {
                    assert_close(*radius as f64, len("radius"), 1e-6, &at("radius (m)"));
                }
                LightShape::Sphere {
                    radius,
                    treat_as_point,
                } => {
                    assert_close(*radius as f64, len("radius"), 1e-6, &at("radius (m)"));
                    assert_eq!(
                        *treat_as_point,
                        v["treatAsPoint"].as_bool().unwrap(),
                        "{path}"
                    );
                }
                // An angle: no unit conversion.
                LightShape::Distant { angle } => {
                    assert_close(*angle as f64, f(&v["angle"]), 1e-6, &at("angle (°)"));
                }
                LightShape::Dome { texture } => assert_eq!(texture, &None, "{path}"),
                other => panic!("{path}: unexpected shape {other:?}"),
            }
        }
    }
    // What Reel carries but does not render as authored is warned about.
    let scene = renderer::world::Scene::new(desc);
    let warnings = scene.warnings.join("\n");
    assert!(
        warnings.contains("/World/Sun: inputs:diffuse"),
        "diffuse 0.5 should be warned: {warnings}"
    );
}

#[test]
fn camera_optics_match_pxr_at_every_frame_and_shutter_sample() {
    let exp = expected("camera_optics");
    let desc = flatten_fixture("camera_optics", "1:3");
    let mpu = f(&exp["meters_per_unit"]);
    let cam = desc.camera.as_ref().expect("a camera");
    assert_eq!(cam.path, "/World/Cam");
    assert_eq!(exp["projection"], "perspective");
    assert_eq!(cam.projection, Projection::Perspective);
    let shutter: [f64; 2] = serde_json::from_value(exp["shutter"].clone()).unwrap();
    assert_eq!(cam.shutter, shutter);
    // The frames and, with the shutter open, each frame's open and close times.
    let samples = exp["samples"].as_array().unwrap();
    let times: Vec<f64> = samples.iter().map(|s| f(&s["time"])).collect();
    assert_eq!(desc.time.samples, times);
    assert!(matches!(cam.lens, Animated::Sampled(_)), "animated optics");
    let mm = mpu * 100.0; // tenths of a scene unit -> millimetres
    for (s, e) in samples.iter().enumerate() {
        let t = times[s];
        let at = |what: &str| format!("camera at time {t}: {what}");
        let lens = cam.lens.at(s);
        let range: [f64; 2] = serde_json::from_value(e["clippingRange"].clone()).unwrap();
        for (ours, theirs, what) in [
            (
                lens.focal_length_mm,
                f(&e["focalLength"]) * mm,
                "focal length (mm)",
            ),
            (
                lens.horizontal_aperture_mm,
                f(&e["horizontalAperture"]) * mm,
                "horizontal aperture (mm)",
            ),
            (
                lens.vertical_aperture_mm,
                f(&e["verticalAperture"]) * mm,
                "vertical aperture (mm)",
            ),
            (
                lens.horizontal_aperture_offset_mm,
                f(&e["horizontalApertureOffset"]) * mm,
                "horizontal aperture offset (mm)",
            ),
            (
                lens.vertical_aperture_offset_mm,
                f(&e["verticalApertureOffset"]) * mm,
                "vertical aperture offset (mm)",
            ),
            (lens.clipping_range_m[0], range[0] * mpu, "near (m)"),
            (lens.clipping_range_m[1], range[1] * mpu, "far (m)"),
            (lens.f_stop, f(&e["fStop"]), "fStop"),
            (
                lens.focus_distance_m,
                f(&e["focusDistance"]) * mpu,
                "focus distance (m)",
            ),
        ] {
            assert_close(ours as f64, theirs, 1e-6, &at(what));
        }
        assert_matrix(
            cam.transform.at(s),
            &e["world_from_camera"],
            &at("world from camera"),
        );
    }
}
