//! The scene format: `.reel` round trips, validation names the broken field, damaged files are
//! refused. Runs without Python.

use glam::{DAffine3, DVec3};
use renderer::scene::*;

/// A scene that uses every kind of data the format holds.
fn sample_scene() -> SceneDesc {
    let time = TimeDesc::from_frames(vec![1.0, 2.0, 3.0], 24.0);
    let tri = MeshDesc {
        path: "/World/Quad".into(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        triangle_faces: vec![0, 0],
        points: Animated::Static(vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ]),
        normals: Some(Primvar {
            interpolation: Interpolation::Constant,
            values: Animated::Static(vec![[0.0, 0.0, 1.0]]),
        }),
        st: Some(Primvar {
            interpolation: Interpolation::FaceVarying,
            values: Animated::Static(vec![[0.0, 0.0]; 6]),
        }),
        display_color: Some(Primvar {
            interpolation: Interpolation::Uniform,
            values: Animated::Static(vec![[0.5; 3]]),
        }),
        triangle_materials: vec![Some(0), None],
        double_sided: true,
        subdivided: false,
    };
    let mut deforming = tri.clone();
    deforming.path = "/World/Cloth".into();
    deforming.points = Animated::Sampled((0..3).map(|i| vec![[i as f32, 0.0, 0.0]; 4]).collect());
    let moving = Animated::Sampled(
        (0..3)
            .map(|i| DAffine3::from_translation(DVec3::new(i as f64, 0.0, 0.0)))
            .collect(),
    );
    let mut material = MaterialDesc::preview_surface_default("/World/Looks/Red");
    material.diffuse_color = Input::Texture(TextureDesc {
        file: "/maps/red.exr".into(),
        channel: "rgb".into(),
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Mirror,
        scale: [1.0; 4],
        bias: [0.0; 4],
        fallback: [0.0, 0.0, 0.0, 1.0],
        source_color_space: "raw".into(),
        st_primvar: "st".into(),
    });
    material.emissive_color = Input::Primvar {
        name: "displayColor".into(),
        fallback: [0.0; 3],
    };
    SceneDesc {
        source: "/shots/a.usda".into(),
        up_axis: UpAxis::Z,
        meters_per_unit: 0.01,
        time,
        meshes: vec![tri, deforming],
        objects: vec![ObjectDesc {
            path: "/World/Quad".into(),
            mesh: 0,
            transform: moving.clone(),
            visible: Animated::Sampled(vec![true, false, true]),
            material: Some(0),
        }],
        instancers: vec![InstancerDesc {
            path: "/World/Scatter".into(),
            prototypes: vec![PrototypeDesc {
                path: "/World/Scatter/P".into(),
                parts: vec![PrototypePart {
                    mesh: 1,
                    transform: Animated::Static(DAffine3::IDENTITY),
                    material: None,
                    visible: Animated::Static(true),
                }],
            }],
            proto_indices: vec![0, 0],
            transforms: Animated::Static(vec![
                DAffine3::IDENTITY,
                DAffine3::from_scale(DVec3::splat(2.0)),
            ]),
            visible: Animated::Static(vec![true, false]),
            instance_paths: vec![],
            instance_materials: vec![Some(0), None],
        }],
        materials: vec![material],
        lights: vec![LightDesc {
            path: "/World/Key".into(),
            shape: LightShape::Rect {
                width: 1.0,
                height: 2.0,
                texture: None,
            },
            transform: moving.clone(),
            emission: Animated::Static(LightEmission {
                intensity: 10.0,
                exposure: 1.0,
                color: [1.0, 0.9, 0.8],
                color_temperature: Some(5600.0),
                diffuse: 1.0,
                specular: 1.0,
            }),
            normalize: true,
            visible: Animated::Static(true),
            emission_keys: Some(vec![LightEmission {
                intensity: 12.0,
                exposure: 0.5,
                color: [1.0, 1.0, 0.9],
                color_temperature: None,
                diffuse: 1.0,
                specular: 1.0,
            }]),
        }],
        camera: Some(CameraDesc {
            path: "/World/Cam".into(),
            transform: moving,
            projection: Projection::Perspective,
            lens: Animated::Static(LensDesc {
                focal_length_mm: 35.0,
                horizontal_aperture_mm: 36.0,
                vertical_aperture_mm: 24.0,
                horizontal_aperture_offset_mm: 0.0,
                vertical_aperture_offset_mm: 0.0,
                clipping_range_m: [0.1, 1000.0],
                f_stop: 2.8,
                focus_distance_m: 5.0,
            }),
            shutter: [-0.25, 0.25],
            exposure: Animated::Static(1.0),
        }),
        render: RenderSettingsDesc {
            reel: ReelSettings {
                samples: Some(64),
                integrator: Some("bdpt".into()),
                ..Default::default()
            },
            ..Default::default()
        },
        warnings: vec!["one warning".into()],
    }
}

#[test]
fn load_of_save_is_identity() {
    let scene = sample_scene();
    scene.validate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shot.reel");
    scene.save(&path).unwrap();
    assert_eq!(SceneDesc::load(&path).unwrap(), scene);
    // No temporary file is left beside the output.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn damaged_files_are_refused() {
    let bytes = sample_scene().to_bytes();
    let p = std::path::Path::new("shot.reel");
    let truncated = SceneDesc::from_bytes(&bytes[..bytes.len() - 10], p).unwrap_err();
    assert!(truncated.to_string().contains("truncated"), "{truncated}");
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0xff;
    assert!(
        SceneDesc::from_bytes(&flipped, p)
            .unwrap_err()
            .to_string()
            .contains("checksum")
    );
    let mut version = bytes.clone();
    version[8] = 99;
    assert!(matches!(
        SceneDesc::from_bytes(&version, p),
        Err(SceneError::Version { found: 99, .. })
    ));
    let usd = SceneDesc::from_bytes(b"#usda 1.0\n(\n)\n                      ", p).unwrap_err();
    assert!(usd.to_string().contains("reel flatten"), "{usd}");
}

#[test]
fn static_data_is_stored_once() {
    let scene = sample_scene();
    let stats = scene.stats();
    assert_eq!(stats.triangles_stored_once, 2);
    assert_eq!(stats.triangles_per_frame, 2);
    assert_eq!(stats.instances, 2);
    assert_eq!(stats.triangles_rendered, 2 + 2 * 2);
    // Making the deforming mesh static shrinks the file by its two extra point samples (each a
    // length byte and 4 × 12 bytes of points) and the sample list's length byte.
    let mut still = scene.clone();
    still.meshes[1].points = Animated::Static(vec![[0.0; 3]; 4]);
    assert_eq!(
        scene.to_bytes().len() - still.to_bytes().len(),
        1 + 2 * (1 + 4 * 12)
    );
}

fn expect_invalid(scene: SceneDesc, prim: &str, needle: &str) {
    match scene.validate() {
        Err(SceneError::Invalid { prim: p, what }) => {
            assert_eq!(p, prim);
            assert!(what.contains(needle), "{what}");
        }
        other => panic!("expected an Invalid error naming {prim}, got {other:?}"),
    }
}

#[test]
fn validation_names_prim_and_field() {
    let mut s = sample_scene();
    s.meshes[0].triangles[1] = [0, 2, 9];
    expect_invalid(s, "/World/Quad", "index 9");

    let mut s = sample_scene();
    s.meshes[1].points = Animated::Sampled(vec![vec![[f32::NAN, 0.0, 0.0]; 4]; 3]);
    expect_invalid(s, "/World/Cloth", "NaN");

    let mut s = sample_scene();
    s.objects[0].transform = Animated::Sampled(vec![DAffine3::IDENTITY; 2]);
    expect_invalid(s, "/World/Quad", "2 samples");

    let mut s = sample_scene();
    s.instancers[0].proto_indices = vec![0, 3];
    expect_invalid(s, "/World/Scatter", "protoIndices");

    let mut s = sample_scene();
    s.meshes[0].st = Some(Primvar {
        interpolation: Interpolation::Vertex,
        values: Animated::Static(vec![[0.0; 2]; 3]),
    });
    expect_invalid(s, "/World/Quad", "st has 3 values");

    let mut s = sample_scene();
    if let Some(cam) = &mut s.camera {
        cam.lens = Animated::Static(LensDesc {
            clipping_range_m: [1.0, 0.5],
            ..*cam.lens.at(0)
        });
    }
    expect_invalid(s, "/World/Cam", "clippingRange");

    let mut s = sample_scene();
    s.objects[0].material = Some(4);
    expect_invalid(s, "/World/Quad", "material id 4");
}

#[test]
fn usd_matrix_is_row_major_with_translation_last() {
    let m = DAffine3::from_translation(DVec3::new(1.0, 2.0, 3.0));
    let rows = usd_matrix(&m);
    assert_eq!(rows[3], [1.0, 2.0, 3.0, 1.0]);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    assert_eq!(from_usd_matrix(&flat.try_into().unwrap()), m);
}
