//! PointInstancer per-instance materials and deforming meshes.

use super::*;

const CARD_FOCAL: f32 = 35.0;
const CARD_RES: u32 = 64;
const CARD_HALF: f32 = 0.3;

/// Three instances of one card prototype (whose part binds `part_material`) at `positions`,
/// each instance binding `instance_materials[i]`, under a sun of irradiance π: a Lambertian
/// surface then shows radiance ρ·E/π = ρ.
fn instancer_shot(
    materials: Vec<MaterialDesc>,
    positions: &[Vec3],
    instance_materials: Vec<Option<u32>>,
    part_material: Option<u32>,
) -> SceneDesc {
    let mut s = scenes::empty("<instancer materials>");
    s.materials = materials;
    s.meshes.push(card(
        "/World/Cards/Proto/Card",
        [-CARD_HALF, CARD_HALF],
        [-CARD_HALF, CARD_HALF],
        0.0,
    ));
    s.instancers.push(InstancerDesc {
        path: "/World/Cards".into(),
        prototypes: vec![PrototypeDesc {
            path: "/World/Cards/Proto".into(),
            parts: vec![PrototypePart {
                mesh: 0,
                transform: Animated::Static(DAffine3::IDENTITY),
                material: part_material,
                visible: Animated::Static(true),
            }],
        }],
        proto_indices: vec![0; positions.len()],
        transforms: Animated::Static(
            positions
                .iter()
                .map(|p| DAffine3::from_translation(p.as_dvec3()))
                .collect(),
        ),
        visible: Animated::Static(vec![true; positions.len()]),
        instance_paths: vec![],
        instance_materials,
    });
    s.lights.push(sun_along_minus_z(std::f32::consts::PI));
    s.camera = Some(scenes::camera(DVec3::ZERO, DVec3::NEG_Z, CARD_FOCAL));
    s.render.resolution = [CARD_RES; 2];
    s
}

/// Checks each instance of `expected` (position, colour): every covered pixel nearest to its
/// projected centre shows its colour (radiance over coverage, to 0.1 %), and those pixels cover
/// the projected card: centroid within 0.05 px, area within 1 %. Returns the measured (centroid,
/// area) per instance.
fn check_instances(film: &Film, expected: &[(Vec3, Rgb)]) -> Result<Vec<(Vec2, f32)>, String> {
    let centres: Vec<Vec2> = expected
        .iter()
        .map(|(p, _)| raster(*p, CARD_FOCAL, CARD_RES))
        .collect();
    let nearest = |i: usize| {
        let px = Vec2::new(
            (i as u32 % film.width) as f32,
            (i as u32 / film.width) as f32,
        );
        let d = |k: usize| (centres[k] - px - Vec2::splat(0.5)).length();
        (0..centres.len())
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))
            .unwrap()
    };
    for i in 0..film.counts.len() {
        if film.alpha(i) > 0.0 {
            let (c, want) = (film.pixel(i) / film.alpha(i), expected[nearest(i)].1);
            if (c - want).abs().max_element() > 1e-3 * want.max_element() {
                return Err(format!(
                    "pixel {i} shows {c}, its instance's colour is {want}"
                ));
            }
        }
    }
    let px_per_m = CARD_FOCAL / 18.0 * CARD_RES as f32 / 2.0;
    let mut measured = Vec::new();
    for (k, (p, _)) in expected.iter().enumerate() {
        let (centroid, area) = coverage(film, |i| nearest(i) == k);
        let want_area = (2.0 * CARD_HALF * px_per_m / -p.z).powi(2);
        if (centroid - centres[k]).length() > 0.05 || (area - want_area).abs() > 0.01 * want_area {
            return Err(format!(
                "instance {k}: centroid {centroid} area {area}, expected {} and {want_area}",
                centres[k]
            ));
        }
        measured.push((centroid, area));
    }
    Ok(measured)
}

/// PointInstancer instances take the material bound on them (`instance_materials`) when the
/// prototype's part binds none: three cards of one prototype bound to red, green and blue
/// Lambertians show exactly ρ·E/π each (E = π), at their projected positions with their projected
/// areas. A part's own binding wins over the instances'. Negative control: the same check with
/// the materials permuted fails.
#[test]
fn point_instancer_instances_take_their_own_materials() {
    let rho = [
        Rgb::new(0.7, 0.07, 0.035),
        Rgb::new(0.05, 0.6, 0.1),
        Rgb::new(0.1, 0.2, 0.8),
    ];
    let materials: Vec<MaterialDesc> = ["/Looks/Red", "/Looks/Green", "/Looks/Blue", "/Looks/Grey"]
        .iter()
        .zip(rho.iter().copied().chain([Rgb::splat(0.5)]))
        .map(|(p, c)| scenes::lambert(p, c.to_array()))
        .collect();
    let positions = [
        Vec3::new(-0.9, -0.4, -4.0),
        Vec3::new(0.0, 0.3, -4.0),
        Vec3::new(0.9, -0.1, -4.0),
    ];
    let d = instancer_shot(
        materials.clone(),
        &positions,
        vec![Some(0), Some(1), Some(2)],
        None,
    );
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: d.render.resolution,
        },
    );
    let got: Vec<(&str, Option<u32>)> = frame
        .instances
        .iter()
        .map(|i| (i.path.as_str(), i.material))
        .collect();
    assert_eq!(
        got,
        [
            ("/World/Cards[0]", Some(0)),
            ("/World/Cards[1]", Some(1)),
            ("/World/Cards[2]", Some(2))
        ]
    );
    let film = render_frame(&frame, &pt(16), &|_, _| {}).film;
    let expected: Vec<(Vec3, Rgb)> = positions.iter().copied().zip(rho).collect();
    let measured = check_instances(&film, &expected).unwrap();
    eprintln!("instancer: (centroid, area) per instance {measured:?}");

    // Negative control: the red card is not where the green one is.
    let permuted = [
        (positions[0], rho[1]),
        (positions[1], rho[2]),
        (positions[2], rho[0]),
    ];
    assert!(check_instances(&film, &permuted).is_err());

    // A binding on the prototype's part is stronger than the instances'.
    let d = instancer_shot(
        materials,
        &positions,
        vec![Some(0), Some(1), Some(2)],
        Some(3),
    );
    let film = film_at(&d, 0, &pt(16));
    let grey: Vec<(Vec3, Rgb)> = positions.iter().map(|&p| (p, Rgb::splat(0.5))).collect();
    check_instances(&film, &grey).unwrap();
}

// ---------------------------------------------------------------------------------------------
// 2. Deforming meshes

/// A card at 3 m whose points are sampled at frames 1 and 2 (`frames`: each frame's x range),
/// or stored once (`frames[0]`) when `deforming` is false.
fn deforming_shot(frames: [[f32; 2]; 2], deforming: bool) -> SceneDesc {
    let mut s = scenes::empty("<deforming card>");
    s.time = TimeDesc::from_frames(vec![1.0, 2.0], 24.0);
    s.materials = vec![scenes::lambert("/Looks/Cloth", [0.5; 3])];
    let shapes: Vec<Vec<[f32; 3]>> = frames
        .iter()
        .map(|&x| {
            let Animated::Static(p) = card("/Cloth", x, [-0.4, 0.4], -3.0).points else {
                unreachable!("quads are static")
            };
            p
        })
        .collect();
    let mut mesh = card("/Cloth", frames[0], [-0.4, 0.4], -3.0);
    if deforming {
        mesh.points = Animated::Sampled(shapes);
    }
    s.meshes.push(mesh);
    s.objects.push(scenes::object("/Cloth", 0, Some(0)));
    s.lights.push(sun_along_minus_z(1.0));
    s.camera = Some(scenes::camera(DVec3::ZERO, DVec3::NEG_Z, CARD_FOCAL));
    s.render.resolution = [CARD_RES; 2];
    s
}

/// The coverage in `film` against the projection of a card spanning `x` (y ∈ [−0.4, 0.4], at
/// depth 3): centroid within 0.05 px, area within 1 %.
fn check_card(film: &Film, x: [f32; 2]) -> Result<(Vec2, f32), String> {
    let (centroid, area) = coverage(film, |_| true);
    let want = raster(
        Vec3::new(0.5 * (x[0] + x[1]), 0.0, -3.0),
        CARD_FOCAL,
        CARD_RES,
    );
    let px_per_m = CARD_FOCAL / 18.0 * CARD_RES as f32 / 2.0 / 3.0;
    let want_area = (x[1] - x[0]) * 0.8 * px_per_m * px_per_m;
    if (centroid - want).length() > 0.05 || (area - want_area).abs() > 0.01 * want_area {
        return Err(format!(
            "centroid {centroid} area {area}, expected {want} and {want_area}"
        ));
    }
    Ok((centroid, area))
}

/// A deforming mesh (`MeshDesc::points` sampled per frame) renders each frame's own shape: the
/// card is 1 m wide at frame 1 and 1.2 m wide, its centre 0.4 m to the right, at frame 2, so the
/// coverage centroid moves by 0.4 m · (35/18) · 32 px / 3 m = 8.30 px and the area grows by
/// 1.2×. Negative control: the same card with its points stored once fails frame 2's check.
#[test]
fn deforming_meshes_render_each_frames_shape() {
    let shapes = [[-0.5, 0.5], [-0.2, 1.0]];
    let d = deforming_shot(shapes, true);
    let (c1, a1) = check_card(&film_at(&d, 0, &pt(16)), shapes[0]).unwrap();
    let (c2, a2) = check_card(&film_at(&d, 1, &pt(16)), shapes[1]).unwrap();
    eprintln!(
        "deforming: centroid {c1} → {c2} (moved {} px), area {a1} → {a2} (×{})",
        c2.x - c1.x,
        a2 / a1
    );
    let rigid = deforming_shot(shapes, false);
    assert!(check_card(&film_at(&rigid, 1, &pt(16)), shapes[1]).is_err());
}

// ---------------------------------------------------------------------------------------------
// 3. 16-bit PNG and JPEG textures
