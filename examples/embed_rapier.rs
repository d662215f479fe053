//! Embedding our robot in someone else's rapier simulation: this program owns the whole rapier
//! pipeline (sets, broad and narrow phase, integration parameters), builds its own floor and a
//! crate, drops a ball, and inserts our Cheetah through the builder (`Robot::insert`). It drives
//! the robot with an open-loop sinusoidal gait through the builder's actuation API
//! (`set_action`, then `before_step` / its own `PhysicsPipeline::step` / `after_step`) and prints
//! what it measures: torso position, and which links touch its crate and ball.
//!
//! `cargo run --release --example embed_rapier [seconds]`

use std::sync::Arc;

use cmsprl::physics::{GRAVITY, Robot, RobotOptions, TERRAIN_GROUPS, integration_parameters};
use cmsprl::robot::RobotModel;
// The rapier the crate builds with, as it re-exports it (no second version to match by hand).
use cmsprl::rapier3d::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let model = Arc::new(RobotModel::load("cheetah")?);

    // The embedding program's world: every set and stage is its own.
    let mut pipeline = PhysicsPipeline::new();
    // Our robots' dt and solver iterations; the program could choose others, but the actuation
    // (servo filters, spring torques) is made for the model's dt.
    let params = integration_parameters(&model);
    let mut islands = IslandManager::new();
    let mut broad_phase = DefaultBroadPhase::default();
    let mut narrow_phase = NarrowPhase::new();
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();
    let mut multibody_joints = MultibodyJointSet::new();
    let mut soft_bodies = SoftBodySet::new();
    let mut ccd = CCDSolver::new();

    // Its own floor (a thin slab, top at z = 0), a crate 4 m ahead, and a ball dropped on the
    // robot's back. TERRAIN_GROUPS: a robot link collides only with members of TERRAIN_GROUP.
    let floor = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)));
    let slab = ColliderBuilder::cuboid(50.0, 5.0, 0.05)
        .friction(model.data.contact.friction as f32)
        .collision_groups(TERRAIN_GROUPS);
    colliders.insert_with_parent(slab, floor, &mut bodies);
    let crate_body = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(4.0, 0.0, 0.15)));
    let crate_collider = colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.15, 0.3, 0.15).density(200.0).collision_groups(TERRAIN_GROUPS),
        crate_body,
        &mut bodies,
    );
    let ball_body = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.0, 1.5)));
    let ball_collider = colliders.insert_with_parent(
        ColliderBuilder::ball(0.1).density(500.0).restitution(0.3).collision_groups(TERRAIN_GROUPS),
        ball_body,
        &mut bodies,
    );

    // Our robot, through the builder, at its zero pose (standing on z = 0).
    let mut cheetah =
        Robot::insert(model.clone(), RobotOptions::default(), &mut bodies, &mut colliders, &mut multibody_joints)?;
    let h = cheetah.handles();
    println!(
        "inserted {}: multibody {:?}, torso body {:?}, {} bodies, {} colliders, {} multibody joints",
        model.name,
        h.multibody,
        h.root,
        h.link_bodies.iter().flatten().collect::<std::collections::HashSet<_>>().len(),
        h.link_colliders.iter().map(Vec::len).sum::<usize>(),
        h.joints.len()
    );

    let dt = model.data.physics.dt;
    let steps = (seconds / dt).round() as usize;
    let report_every = (0.5 / dt).round() as usize;
    let n_links = model.description.links.len();
    let (mut on_crate, mut on_ball) = (vec![false; n_links], vec![false; n_links]);
    let (mut crate_hits, mut ball_hits) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
    let mut action = vec![0.0f32; model.action_dim()];
    println!(
        "{:>5} {:>8} {:>7} {:>7} {:>8} {:>7}  links touching crate / ball",
        "t s", "torso x", "z", "pitch", "crate x", "ball z"
    );
    for step in 0..steps {
        // Open-loop bounding gait at 1.5 Hz, amplitude 0.8: front legs half a period from the back
        // legs, each leg's shin and foot 1 rad ahead of its thigh (picked by a small scan on flat
        // ground: over 1 m/s with the torso pitching less than 0.4 rad).
        let t = step as f64 * dt;
        for (i, a) in action.iter_mut().enumerate() {
            let phase = if i < 3 { 0.0 } else { std::f64::consts::PI } + 1.0 * (i % 3) as f64;
            *a = (0.8 * (2.0 * std::f64::consts::PI * 1.5 * t + phase).sin()) as f32;
        }
        cheetah.set_action(&action)?;

        cheetah.before_step(&mut bodies, &multibody_joints)?;
        pipeline.step(
            GRAVITY,
            &params,
            &mut islands,
            &mut broad_phase,
            &mut narrow_phase,
            &mut bodies,
            &mut colliders,
            &mut impulse_joints,
            &mut multibody_joints,
            &mut soft_bodies,
            &mut ccd,
            &(),
            &(),
        );
        cheetah.after_step(&mut bodies, &mut multibody_joints, dt)?;

        let view = cheetah.view(&multibody_joints)?;
        view.links_touching(&narrow_phase, |c| c == crate_collider, &mut on_crate);
        view.links_touching(&narrow_phase, |c| c == ball_collider, &mut on_ball);
        let names = |touch: &[bool]| -> Vec<String> {
            (0..n_links).filter(|&l| touch[l]).map(|l| model.description.links[l].name.clone()).collect()
        };
        crate_hits.extend(names(&on_crate));
        ball_hits.extend(names(&on_ball));
        if (step + 1) % report_every == 0 {
            let torso = view.torso_pose().translation;
            println!(
                "{:>5.2} {:>8.3} {:>7.3} {:>7.3} {:>8.3} {:>7.3}  {:?} / {:?}",
                (step + 1) as f64 * dt,
                torso.x,
                torso.z,
                view.torso_pitch(),
                bodies[crate_body].translation().x,
                bodies[ball_body].translation().z,
                names(&on_crate),
                names(&on_ball),
            );
        }
    }
    let view = cheetah.view(&multibody_joints)?;
    println!(
        "after {seconds} s: torso x {:.3} m, height {:.3} m; crate moved {:.3} m; links that touched the crate {:?}, the ball {:?}",
        view.torso_pose().translation.x,
        view.torso_pose().translation.z,
        bodies[crate_body].translation().x - 4.0,
        crate_hits,
        ball_hits
    );
    Ok(())
}
