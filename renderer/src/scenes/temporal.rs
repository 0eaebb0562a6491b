//! Animated shots for the multi-frame pass: each one a case the reuse must get right — a camera
//! moving through a static box, a ball crossing it (disocclusion), a light moving (nothing it
//! lights may be reused), a glossy floor under a panning camera.

use glam::{DAffine3, DVec3};

use super::{add, camera, cornell_box, sphere};
use crate::scene::{Animated, SceneDesc, TimeDesc};

/// Frames 1 ..= `frames`, one time sample per frame, closed shutter.
fn frames_of(s: &mut SceneDesc, frames: usize) {
    let f: Vec<f64> = (1..=frames).map(|i| i as f64).collect();
    s.time = TimeDesc {
        frames: f.clone(),
        samples: f,
        time_codes_per_second: 24.0,
        frames_per_second: 24.0,
    };
}

/// Frame `i`'s place in a shot of `frames`: 0 at the first, 1 at the last.
fn progress(i: usize, frames: usize) -> f64 {
    if frames > 1 {
        i as f64 / (frames - 1) as f64
    } else {
        0.0
    }
}

/// Placements sliding along X through x = 0.5 at height `y` and depth `z`, `travel` metres from
/// the first frame to the last.
fn sliding(frames: usize, travel: f64, y: f64, z: f64) -> Animated<DAffine3> {
    Animated::Sampled(
        (0..frames)
            .map(|i| {
                let u = progress(i, frames);
                DAffine3::from_translation(DVec3::new(0.5 + travel * (u - 0.5), y, z))
            })
            .collect(),
    )
}

/// The camera at each frame: `at(u)` for u from 0 (first frame) to 1 (last) gives the eye and
/// the point looked at.
fn animate_camera(s: &mut SceneDesc, frames: usize, at: impl Fn(f64) -> (DVec3, DVec3)) {
    let keys = (0..frames)
        .map(|i| {
            let (eye, target) = at(progress(i, frames));
            DAffine3::look_at_rh(eye, target, DVec3::Y).inverse()
        })
        .collect();
    if let Some(c) = s.camera.as_mut() {
        c.transform = Animated::Sampled(keys);
    }
}

/// The Cornell box (rect light) seen by a camera dollying sideways and turning to keep the box
/// in view: `travel` metres from left to right over the shot.
pub fn dolly_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = cornell_box(true);
    frames_of(&mut s, frames);
    animate_camera(&mut s, frames, |u| {
        let x = 0.5 + travel * (u - 0.5);
        (DVec3::new(x, 0.5, 2.2), DVec3::new(0.5, 0.5, 0.0))
    });
    s
}

/// [`dolly_box`] with a ball (radius 0.15) flying across the box in front of the back wall,
/// `travel` metres over the shot: geometry that moves, shadows that move, walls it uncovers.
pub fn ball_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = dolly_box(frames, 0.1);
    add_ball(&mut s, frames, travel);
    s
}

/// Adds [`ball_box`]'s ball (white, radius 0.15) flying `travel` metres across the box.
fn add_ball(s: &mut SceneDesc, frames: usize, travel: f64) {
    let ball = s.meshes.len() as u32;
    add(s, sphere("/Ball", 0.15, 12, 24), Some(0));
    let keys = sliding(frames, travel, 0.3, 0.45);
    let o = s
        .objects
        .iter_mut()
        .find(|o| o.mesh == ball)
        .expect("the ball");
    o.transform = keys;
}

/// [`ball_box`] with the ball clear-coated like the demo shot's: a red base of roughness 0.3
/// under a full clearcoat of roughness 0.05. The coat reflects an image of the box's light onto
/// the walls and floor that moves with the ball: light a narrow lobe on a moving object focuses,
/// which no frame but its own can reuse.
pub fn coated_ball_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = ball_box(frames, travel);
    let mut coat = super::transport::ggx("/Looks/Coat", [0.8, 0.1, 0.05], 0.3, 0.0);
    coat.clearcoat = crate::scene::Input::Constant(1.0);
    coat.clearcoat_roughness = crate::scene::Input::Constant(0.05);
    s.materials.push(coat);
    let coat = s.materials.len() as u32 - 1;
    if let Some(o) = s.objects.iter_mut().find(|o| o.path == "/Ball") {
        o.material = Some(coat);
    }
    s
}

/// [`dolly_box`] with a large ball (radius 0.3, white) in the middle of the box, sliding
/// `travel` metres sideways and turning a sixteenth of a turn about the vertical over the shot:
/// a moving object that fills much of the frame, its first hits carried with it.
pub fn big_ball_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = dolly_box(frames, 0.1);
    let ball = s.meshes.len() as u32;
    add(&mut s, sphere("/BigBall", 0.3, 16, 32), Some(0));
    let keys = (0..frames)
        .map(|i| {
            let u = progress(i, frames);
            let turn = glam::DQuat::from_rotation_y(std::f64::consts::FRAC_PI_8 * u);
            DAffine3::from_rotation_translation(
                turn,
                DVec3::new(0.5 + travel * (u - 0.5), 0.35, 0.5),
            )
        })
        .collect();
    let o = s
        .objects
        .iter_mut()
        .find(|o| o.mesh == ball)
        .expect("the ball");
    o.transform = Animated::Sampled(keys);
    s
}

/// [`ball_box`] lit by the Cornell box's emissive ceiling panel (a mesh) instead of its rect
/// light, its back wall glossy (GGX of perceptual `roughness`, `metallic`): a practical that is
/// part of the set, beside geometry that moves. The panel's triangles are the same lights in
/// every frame, so the pass shifts paths through the ball and, where the wall can focus light
/// (a metal below the reuse roughness, 0.3: `Material::may_focus_light`), traces light onto
/// every lens of the window.
pub fn glowing_panel_ball(frames: usize, travel: f64, roughness: f32, metallic: f32) -> SceneDesc {
    let mut s = cornell_box(false);
    s.materials.push(super::transport::ggx(
        "/Looks/Gloss",
        [0.73; 3],
        roughness,
        metallic,
    ));
    let gloss = s.materials.len() as u32 - 1;
    if let Some(o) = s.objects.iter_mut().find(|o| o.path == "/Box/Back") {
        o.material = Some(gloss);
    }
    frames_of(&mut s, frames);
    animate_camera(&mut s, frames, |u| {
        let x = 0.5 + 0.1 * (u - 0.5);
        (DVec3::new(x, 0.5, 2.2), DVec3::new(0.5, 0.5, 0.0))
    });
    add_ball(&mut s, frames, travel);
    s
}

/// [`dolly_box`] with a blob (a sphere of radius 0.18 on the floor's middle) whose surface
/// ripples over the shot: points moved along their radius by `amplitude` × a wave that travels
/// round it once over the shot. A deforming mesh: the blob's points differ every frame, so
/// nothing seen on it is reused, while what it shadows and uncovers changes a little each frame.
pub fn deforming_box(frames: usize, amplitude: f32) -> SceneDesc {
    let mut s = dolly_box(frames, 0.1);
    let mut blob = sphere("/Blob", 0.18, 12, 24);
    let rest = blob.points.at(0).clone();
    blob.points = Animated::Sampled(
        (0..frames)
            .map(|i| {
                let phase = std::f32::consts::TAU * i as f32 / frames.max(1) as f32;
                rest.iter()
                    .map(|&[x, y, z]| {
                        let p = glam::Vec3::new(x, y, z);
                        let phi = z.atan2(x);
                        let k = 1.0
                            + amplitude * (3.0 * phi + phase).sin() * (1.0 - (y / 0.18).powi(2));
                        (p * k).to_array()
                    })
                    .collect()
            })
            .collect(),
    );
    let id = s.meshes.len() as u32;
    add(&mut s, blob, Some(0));
    let o = s
        .objects
        .iter_mut()
        .find(|o| o.mesh == id)
        .expect("the blob");
    o.transform = Animated::Static(DAffine3::from_translation(DVec3::new(0.5, 0.2, 0.5)));
    s
}

/// [`dolly_box`] whose rect light slides `travel` metres along the ceiling over the shot.
pub fn moving_light_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = dolly_box(frames, 0.2);
    for l in &mut s.lights {
        let m = *l.transform.at(0);
        l.transform = Animated::Sampled(
            (0..frames)
                .map(|i| {
                    let u = progress(i, frames);
                    DAffine3::from_translation(DVec3::new(travel * (u - 0.5), 0.0, 0.0)) * m
                })
                .collect(),
        );
    }
    s
}

/// [`dolly_box`] with a practical: a small sphere light (radius 0.04) low in the box's back
/// left corner whose intensity flickers from frame to frame (between 0.3 and 1 of its peak, by
/// a fixed irregular pattern), its peak power `share` of the ceiling light's. Paths it ends
/// change every frame; the ceiling light's do not.
pub fn flicker_box(frames: usize, share: f32) -> SceneDesc {
    let mut s = dolly_box(frames, 0.6);
    let ceiling = s.lights[0].clone();
    let peak = {
        let e = ceiling.emission.at(0);
        let (w, h) = match ceiling.shape {
            crate::scene::LightShape::Rect { width, height, .. } => (width, height),
            _ => (1.0, 1.0),
        };
        // A Lambertian rect emits π · area · L; a sphere of radius r, 4π² r² · L.
        let r = 0.04f32;
        share * e.intensity * w * h / (4.0 * std::f32::consts::PI * r * r)
    };
    let mut bulb = super::light(
        "/Lights/Practical",
        crate::scene::LightShape::Sphere {
            radius: 0.04,
            treat_as_point: false,
        },
        DAffine3::from_translation(DVec3::new(0.15, 0.25, 0.2)),
        peak,
        false,
    );
    key_intensity(&mut bulb, frames, flickering);
    s.lights.push(bulb);
    s
}

/// Outdoors under a sky that dims and brightens: a grey ground with a red ball and a white
/// card, lit by a dome whose intensity changes from frame to frame (clouds passing) and a
/// steady sun of `sun_angle` degrees, seen by a camera dollying `travel` metres sideways.
/// Paths that reach the sky or the sun are the same in every frame but for the dome's
/// emission: the pass reuses them scaled by each light's radiance (the sun's by 1), an escaped
/// camera path split between the two lights that shine along its direction.
pub fn dimming_sky(frames: usize, travel: f64, sun_angle: f32) -> SceneDesc {
    let mut s = super::empty("<dimming sky>");
    s.materials = vec![
        super::lambert("/Looks/Grey", [0.5; 3]),
        super::lambert("/Looks/Red", [0.7, 0.15, 0.1]),
        super::lambert("/Looks/White", [0.8; 3]),
    ];
    add(&mut s, super::ground("/Ground", 4.0), Some(0));
    let mut ball = sphere("/Ball", 0.35, 16, 32);
    if let Animated::Static(p) = &mut ball.points {
        for q in p.iter_mut() {
            q[0] -= 0.3;
            q[1] += 0.35;
        }
    }
    add(&mut s, ball, Some(1));
    let card = [
        [0.2, 0., -0.5],
        [0.9, 0., -0.5],
        [0.9, 0.6, -0.5],
        [0.2, 0.6, -0.5],
    ];
    add(&mut s, super::quad("/Card", card), Some(2));
    let mut sky = super::light(
        "/Lights/Sky",
        crate::scene::LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.6,
        false,
    );
    key_intensity(&mut sky, frames, dimming);
    s.lights.push(sky);
    let sun = DAffine3::from_rotation_y(0.6) * DAffine3::from_rotation_x(-0.9);
    outdoors(&mut s, frames, travel, (sun_angle, sun), [0.9, 2.6, 0.3]);
    s
}

/// [`big_ball_box`] with its ceiling light flickering from frame to frame (between 0.3 and 1 of
/// its intensity, [`flicker_box`]'s pattern): every path through the moving ball ends on a
/// light whose emission alone changes.
pub fn flicker_ball_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = big_ball_box(frames, travel);
    key_intensity(&mut s.lights[0], frames, flickering);
    s
}

/// [`ball_box`]'s ball flying `travel` metres over a grey ground under a still camera, a steady
/// dome and a sun of `sun_angle` degrees (0: a delta direction, a distant light's default in
/// Maya and Arnold): sunlight on a moving object, and bounced off it onto the ground.
pub fn sunlit_ball(frames: usize, travel: f64, sun_angle: f32) -> SceneDesc {
    let mut s = super::empty("<sunlit ball>");
    s.materials = vec![
        super::lambert("/Looks/White", [0.8; 3]),
        super::lambert("/Looks/Grey", [0.5; 3]),
    ];
    add(&mut s, super::ground("/Ground", 3.0), Some(1));
    add_ball(&mut s, frames, travel);
    s.lights.push(super::light(
        "/Lights/Sky",
        crate::scene::LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.3,
        false,
    ));
    let sun = DAffine3::from_rotation_y(0.5) * DAffine3::from_rotation_x(-0.8);
    outdoors(&mut s, frames, 0.0, (sun_angle, sun), [0.8, 2.2, 0.3]);
    s
}

/// Keys `light`'s intensity over `frames` frames: its own times `factor(frame)`.
fn key_intensity(light: &mut crate::scene::LightDesc, frames: usize, factor: fn(usize) -> f32) {
    let e = *light.emission.at(0);
    light.emission = Animated::Sampled(
        (0..frames)
            .map(|i| crate::scene::LightEmission {
                intensity: e.intensity * factor(i),
                ..e
            })
            .collect(),
    );
}

/// A practical flickering: between 0.3 and 1 of its intensity, in no simple order.
fn flickering(frame: usize) -> f32 {
    0.3 + 0.7 * (((frame * 7 + 3) % 11) as f32 / 10.0)
}

/// A sky dimming and brightening (clouds passing): between 0.35 and 1 of its intensity.
fn dimming(frame: usize) -> f32 {
    0.35 + 0.65 * (((frame * 5 + 2) % 7) as f32 / 6.0)
}

/// [`sunlit_ball`] (a sun of zero angle) with its dome dimming and brightening from frame to
/// frame as [`dimming_sky`]'s (clouds passing): sky light on a moving object, and bounced off
/// it, from a light at infinity whose emission alone changes.
pub fn dimming_sunlit_ball(frames: usize, travel: f64) -> SceneDesc {
    let mut s = sunlit_ball(frames, travel, 0.0);
    let sky = s
        .lights
        .iter_mut()
        .find(|l| l.path == "/Lights/Sky")
        .expect("the sky");
    key_intensity(sky, frames, dimming);
    s
}

/// `s` under a sun of `angle` degrees turned by `turn` (intensity 2), seen at 64 × 48 by a
/// 35 mm camera at height `eye_y` and depth `eye_z` looking at (0, `target_y`, 0), dollying
/// `travel` metres sideways over `frames` frames.
fn outdoors(
    s: &mut SceneDesc,
    frames: usize,
    travel: f64,
    (angle, turn): (f32, DAffine3),
    [eye_y, eye_z, target_y]: [f64; 3],
) {
    s.lights.push(super::light(
        "/Lights/Sun",
        crate::scene::LightShape::Distant { angle },
        turn,
        2.0,
        false,
    ));
    let target = DVec3::new(0.0, target_y, 0.0);
    s.camera = Some(camera(DVec3::new(0.0, eye_y, eye_z), target, 35.0));
    frames_of(s, frames);
    animate_camera(s, frames, |u| {
        (DVec3::new(travel * (u - 0.5), eye_y, eye_z), target)
    });
    s.render.resolution = [64, 48];
}

/// [`dolly_box`] (its ceiling light steady) with a dome shining in through the open front
/// that dims and brightens from frame to frame, as [`dimming_sky`]'s: an interior under a
/// changing sky, the sky's light reaching the walls through the opening.
pub fn dimming_sky_box(frames: usize, travel: f64) -> SceneDesc {
    let mut s = dolly_box(frames, travel);
    let sky = dimming_sky(frames, 0.0, 0.53)
        .lights
        .into_iter()
        .find(|l| l.path == "/Lights/Sky")
        .expect("the sky");
    s.lights.push(sky);
    s
}

/// A fence of thin white slats against the sky (a dome and a sun of 5°), seen by a camera
/// dollying `travel` metres sideways: most pixels show both a slat and the sky between them,
/// so the sky's share of a pixel carries most of its noise (the case the background records
/// are for, [`crate::integrator::bdpt::record::Record::at_infinity`]). With `dimming`, the
/// dome dims and brightens as [`dimming_sky`]'s.
pub fn fence_sky(frames: usize, travel: f64, dimming: bool) -> SceneDesc {
    let mut s = super::empty("<fence under the sky>");
    s.materials = vec![super::lambert("/Looks/White", [0.8; 3])];
    for i in 0..17 {
        let x = -1.0 + 0.125 * i as f32;
        let slat = [
            [x, 0., 0.],
            [x + 0.035, 0., 0.],
            [x + 0.035, 1.2, 0.],
            [x, 1.2, 0.],
        ];
        add(
            &mut s,
            super::quad(&format!("/Fence/Slat{i}"), slat),
            Some(0),
        );
    }
    let sky = if dimming {
        dimming_sky(frames, 0.0, 5.0)
            .lights
            .into_iter()
            .find(|l| l.path == "/Lights/Sky")
            .expect("the sky")
    } else {
        super::light(
            "/Lights/Sky",
            crate::scene::LightShape::Dome { texture: None },
            DAffine3::IDENTITY,
            0.5,
            false,
        )
    };
    s.lights.push(sky);
    let sun = DAffine3::from_rotation_y(0.4) * DAffine3::from_rotation_x(-0.7);
    outdoors(&mut s, frames, travel, (5.0, sun), [0.6, 2.4, 0.6]);
    s
}

/// The glossy Cornell box (GGX floor and walls of `roughness`) under a camera panning across.
pub fn glossy_pan(frames: usize, roughness: f32) -> SceneDesc {
    let mut s = super::transport::glossy_box(roughness);
    if s.lights.is_empty() {
        // The glossy box is lit by its emissive quad; nothing to change.
    }
    frames_of(&mut s, frames);
    animate_camera(&mut s, frames, |u| {
        let x = 0.5 + 0.4 * (u - 0.5);
        (
            DVec3::new(x, 0.5, 2.2),
            DVec3::new(0.5 + 0.3 * (u - 0.5), 0.5, 0.0),
        )
    });
    let _ = camera;
    s
}

/// [`glossy_pan`] with every glossy surface a plastic (the block too: the metallic workflow's
/// 4 % specular over a diffuse base): no metal or glass, nothing that focuses light (no light
/// tracing in the pass), and below the reuse roughness narrow highlights over a diffuse base.
pub fn plastic_pan(frames: usize, roughness: f32) -> SceneDesc {
    plastic_block(glossy_pan(frames, roughness))
}

/// [`plastic_pan`] with every surface of the box a glossy plastic of its colour at
/// `roughness` (the walls, floor and ceiling too): a room of lacquer, nearly every pixel a
/// highlight over a diffuse base.
pub fn plastic_room(frames: usize, roughness: f32) -> SceneDesc {
    let mut s = plastic_pan(frames, roughness);
    for m in &mut s.materials {
        m.use_specular_workflow = false;
        m.metallic = crate::scene::Input::Constant(0.0);
        m.roughness = crate::scene::Input::Constant(roughness);
    }
    s
}

/// [`glossy_hold`] with every glossy surface a plastic ([`plastic_pan`]).
pub fn plastic_hold(frames: usize, roughness: f32, held: std::ops::Range<usize>) -> SceneDesc {
    plastic_block(glossy_hold(frames, roughness, held))
}

/// The glossy box's metal block made a plastic of the metal's colour (metallic 0).
fn plastic_block(mut s: SceneDesc) -> SceneDesc {
    let metal = s
        .materials
        .iter_mut()
        .find(|m| m.path == "/Looks/Metal")
        .expect("the glossy box's metal");
    metal.path = "/Looks/TintedPlastic".into();
    metal.metallic = crate::scene::Input::Constant(0.0);
    s
}

/// The glossy Cornell box with narrow lobes (`roughness` below the reuse threshold) under a
/// camera that holds still over the frames in `held` (indices from 0) and pans a step between
/// every other pair of frames: a locked-off shot's glossy first hits, reused only where the
/// whole window holds still.
pub fn glossy_hold(frames: usize, roughness: f32, held: std::ops::Range<usize>) -> SceneDesc {
    let mut s = super::transport::glossy_box(roughness);
    frames_of(&mut s, frames);
    let last = frames.saturating_sub(1).max(1) as f64;
    animate_camera(&mut s, frames, |u| {
        let i = (u * last).round() as usize;
        // The steps the camera took up to frame i: none between two held frames.
        let steps = (1..=i)
            .filter(|&j| !(held.contains(&(j - 1)) && held.contains(&j)))
            .count() as f64;
        let v = steps / last;
        (
            DVec3::new(0.5 + 0.4 * v, 0.5, 2.2),
            DVec3::new(0.5 + 0.3 * v, 0.5, 0.0),
        )
    });
    s
}

/// Glass ball, point light and sharp sun over a plane ([`super::transport::mixed_lights`] with
/// the ball made glass), seen by a camera dollying `travel` metres sideways: caustics of delta
/// lights, which only light tracing onto the lens finds.
pub fn caustic_dolly(frames: usize, travel: f64) -> SceneDesc {
    let mut s = super::transport::mixed_lights();
    s.materials
        .push(super::transport::glass("/Looks/Glass", 1.5));
    let glass = s.materials.len() as u32 - 1;
    if let Some(ball) = s.objects.iter_mut().find(|o| o.path == "/Ball") {
        ball.material = Some(glass);
    }
    frames_of(&mut s, frames);
    animate_camera(&mut s, frames, |u| {
        (
            DVec3::new(travel * (u - 0.5), 1.5, 3.0),
            DVec3::new(0.0, 0.3, 0.0),
        )
    });
    s
}

/// A glass ball on a grey ground under a point light behind and above it, seen close up by a
/// camera dollying `travel` metres sideways: the light the ball focuses onto the ground in
/// front of it (a caustic that only light tracing onto the lens finds) fills a good part of
/// the picture. A dim dome lights the rest. With `blocker`, a 0.3 m card slides 0.9 m across
/// the light's way to the ball over the shot, its shadow crossing the caustic.
pub fn caustic_closeup(frames: usize, travel: f64, blocker: bool) -> SceneDesc {
    let mut s = super::empty("<caustic close-up>");
    s.materials = vec![
        super::lambert("/Looks/Grey", [0.6; 3]),
        super::transport::glass("/Looks/Glass", 1.5),
    ];
    add(&mut s, super::ground("/Ground", 3.0), Some(0));
    let mut ball = sphere("/Ball", 0.4, 24, 48);
    if let Animated::Static(p) = &mut ball.points {
        for q in p.iter_mut() {
            q[1] += 0.4;
        }
    }
    add(&mut s, ball, Some(1));
    if blocker {
        // Facing the bulb, halfway to the ball; `sliding` adds 0.5 to x.
        add(
            &mut s,
            super::quad(
                "/Blocker",
                [
                    [-0.65, 0.75, -0.6],
                    [-0.35, 0.75, -0.6],
                    [-0.35, 1.05, -0.6],
                    [-0.65, 1.05, -0.6],
                ],
            ),
            Some(0),
        );
        let card = s.meshes.len() as u32 - 1;
        if let Some(o) = s.objects.iter_mut().find(|o| o.mesh == card) {
            o.transform = sliding(frames, 0.9, 0.0, 0.0);
        }
    }
    s.lights.push(super::light(
        "/Bulb",
        crate::scene::LightShape::Sphere {
            radius: 0.0,
            treat_as_point: true,
        },
        DAffine3::from_translation(DVec3::new(0.0, 1.0, -1.2)),
        1.5,
        false,
    ));
    s.lights.push(super::light(
        "/Sky",
        crate::scene::LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.3,
        false,
    ));
    s.camera = Some(camera(
        DVec3::new(0.0, 1.2, 2.2),
        DVec3::new(0.0, 0.2, 0.6),
        35.0,
    ));
    frames_of(&mut s, frames);
    animate_camera(&mut s, frames, |u| {
        (
            DVec3::new(travel * (u - 0.5), 1.2, 2.2),
            DVec3::new(0.0, 0.2, 0.6),
        )
    });
    s.render.resolution = [64, 64];
    s
}

/// [`ball_box`] with a glossy ball (GGX, roughness 0.4) and a dome shining in through the open
/// side: moving geometry under a light at infinity, with something that reflects it.
pub fn glossy_ball_under_dome(frames: usize, travel: f64) -> SceneDesc {
    let mut s = ball_box(frames, travel);
    s.materials.push(super::transport::ggx(
        "/Looks/Gloss",
        [0.8, 0.3, 0.2],
        0.4,
        0.0,
    ));
    let gloss = s.materials.len() as u32 - 1;
    if let Some(ball) = s.objects.iter_mut().find(|o| o.path == "/Ball") {
        ball.material = Some(gloss);
    }
    s.lights.push(super::light(
        "/Sky",
        crate::scene::LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.5,
        false,
    ));
    s
}

/// A back wall lit only by a white card that slides `travel` metres sideways over the shot,
/// above the camera's view: the rect light under the card faces up, toward it, and the camera
/// and every wall point it sees lie behind the light's plane, so every path that lights the
/// wall bounces off the moving card (the case the shift of paths through moving objects exists
/// for: frame by frame, and a pass that keeps such paths to their own frame, reuse nothing of
/// the wall's light).
pub fn bounce_card(frames: usize, travel: f64) -> SceneDesc {
    let mut s = super::empty("<bounce card>");
    s.materials = vec![super::lambert("/Looks/White", [0.8; 3])];
    add(
        &mut s,
        super::quad(
            "/Wall",
            [[-1., -1., 0.], [2., -1., 0.], [2., 2., 0.], [-1., 2., 0.]],
        ),
        Some(0),
    );
    // Horizontal, facing down (Lambert reflects on both sides).
    add(
        &mut s,
        super::quad(
            "/Card",
            [
                [-0.4, 0., 0.1],
                [-0.4, 0., 1.5],
                [0.4, 0., 1.5],
                [0.4, 0., 0.1],
            ],
        ),
        Some(0),
    );
    let card = s.meshes.len() as u32 - 1;
    if let Some(o) = s.objects.iter_mut().find(|o| o.mesh == card) {
        o.transform = sliding(frames, travel, 1.8, 0.0);
    }
    // A rect light emits along its local −Z: turned to face up (+Y).
    let m = DAffine3::from_translation(DVec3::new(0.5, 1.3, 1.0))
        * DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2);
    s.lights.push(super::light(
        "/Lights/Key",
        crate::scene::LightShape::Rect {
            width: 0.3,
            height: 0.3,
            texture: None,
        },
        m,
        400.0,
        false,
    ));
    s.camera = Some(camera(
        DVec3::new(0.5, 0.5, 2.2),
        DVec3::new(0.5, 0.3, 0.0),
        40.0,
    ));
    frames_of(&mut s, frames);
    s.render.resolution = [64, 64];
    s
}

/// [`bounce_card`] lit by a sun of `sun_angle` degrees shining straight up onto the card's
/// underside instead of its rect light: the wall, edge-on to the sun, is lit only by sunlight
/// the moving card bounces onto it, and a light subpath from the sun reaches it only through
/// the card.
pub fn sunlit_card(frames: usize, travel: f64, sun_angle: f32) -> SceneDesc {
    let mut s = bounce_card(frames, travel);
    s.lights.clear();
    // A distant light shines along its local −Z: turned to shine up (+Y).
    s.lights.push(super::light(
        "/Lights/Sun",
        crate::scene::LightShape::Distant { angle: sun_angle },
        DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2),
        3.0,
        false,
    ));
    s
}

/// [`bounce_card`] whose key is a glowing panel (an emissive mesh, facing up, the rect light's
/// size, place and radiance) instead of a rect light: paths through the moving card end on
/// emissive triangles that are the same lights in every frame.
pub fn bounce_card_glowing(frames: usize, travel: f64) -> SceneDesc {
    let mut s = bounce_card(frames, travel);
    s.lights.clear();
    let mut glow = super::lambert("/Looks/Glow", [0.0; 3]);
    glow.emissive_color = crate::scene::Input::Constant([400.0; 3]);
    s.materials.push(glow);
    let glow = s.materials.len() as u32 - 1;
    // Wound so its normal, the side it emits from, points up (+Y).
    add(
        &mut s,
        super::quad(
            "/Lights/Panel",
            [
                [0.35, 1.3, 0.85],
                [0.35, 1.3, 1.15],
                [0.65, 1.3, 1.15],
                [0.65, 1.3, 0.85],
            ],
        ),
        Some(glow),
    );
    s
}

/// [`bounce_card`] with a card that deforms instead: a grid of `cells` × `cells` squares whose
/// points slide `travel` metres along X over the shot and bend (its edges along Z rising and
/// falling `bend` metres against its middle), its transform still — the case the shift carries
/// a vertex by its triangle and barycentric coordinates.
pub fn flapping_card(frames: usize, travel: f64, bend: f32, cells: u32) -> SceneDesc {
    let mut s = bounce_card(frames, travel);
    let card = s
        .objects
        .iter()
        .position(|o| o.path == "/Card")
        .expect("the card");
    let n = cells.max(1);
    let corner = |i: u32, j: u32| {
        let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
        [-0.4 + 0.8 * u, 0.0, 0.1 + 1.4 * v]
    };
    let rest: Vec<[f32; 3]> = (0..=n)
        .flat_map(|j| (0..=n).map(move |i| corner(i, j)))
        .collect();
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 2, a + n + 1);
            // Wound as the quad of `bounce_card` (its front facing down).
            triangles.push([a, d, c]);
            triangles.push([a, c, b]);
        }
    }
    let mut mesh = super::mesh("/Card", rest.clone(), triangles);
    mesh.points = Animated::Sampled(
        (0..frames)
            .map(|f| {
                let u = progress(f, frames);
                let dx = (travel * (u - 0.5)) as f32;
                let lift = bend * (std::f32::consts::TAU * u as f32).sin();
                rest.iter()
                    .map(|&[x, y, z]| {
                        let e = (x / 0.4).powi(2);
                        [x + dx, y + lift * (e - 1.0 / 3.0), z]
                    })
                    .collect()
            })
            .collect(),
    );
    let id = s.objects[card].mesh as usize;
    s.meshes[id] = mesh;
    s.objects[card].transform =
        Animated::Static(DAffine3::from_translation(DVec3::new(0.5, 1.8, 0.0)));
    s
}
