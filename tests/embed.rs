//! The builder (`Robot::insert`) used from a rapier pipeline the test owns: the same trajectories
//! as `World`, bit for bit; a collider of the caller's own that the robot stands on; `set_state`
//! on a robot that has moved; and typed errors for sets that do not hold the robot.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::physics::{
    GRAVITY, HandleError, Robot, RobotOptions, State, StateError, TERRAIN_GROUPS, Terrain, World, WorldOptions, Wrench,
    insert_terrain, integration_parameters,
};
use cmsprl::robot::{RobotModel, Root};
use rapier3d::prelude::*;

/// A rapier world as an embedding program would keep it: every set and stage its own.
struct CallerWorld {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl CallerWorld {
    fn new(model: &RobotModel) -> Self {
        CallerWorld {
            pipeline: PhysicsPipeline::new(),
            params: integration_parameters(model),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        }
    }

    /// One physics step of the robot in this pipeline: the builder's before/after pair around it.
    fn step(&mut self, robot: &mut Robot) {
        robot.before_step(&mut self.bodies, &self.multibody_joints).unwrap();
        self.pipeline.step(
            GRAVITY,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        let dt = robot.model().data.physics.dt;
        robot.after_step(&mut self.bodies, &mut self.multibody_joints, dt).unwrap();
    }

    fn insert(&mut self, model: Arc<RobotModel>) -> Robot {
        Robot::insert(model, RobotOptions::default(), &mut self.bodies, &mut self.colliders, &mut self.multibody_joints)
            .unwrap()
    }
}

fn model(robot: &str) -> Arc<RobotModel> {
    Arc::new(RobotModel::load(robot).unwrap())
}

/// A noisy start above the floor, as a task reset would give.
fn start_state(world: &World, rng: &mut ChaCha8Rng) -> State {
    let mut s = world.state();
    s.qpos.iter_mut().for_each(|q| *q += rng.random_range(-0.1..=0.1));
    s.qvel.iter_mut().for_each(|v| *v = rng.random_range(-0.5..=0.5));
    match world.model().root {
        Root::Planar { z, .. } => s.qpos[z] += 0.3,
        Root::Free { .. } => {
            let n = s.qpos[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
            s.qpos[3..7].iter_mut().for_each(|x| *x /= n);
            s.qpos[2] += 0.3;
        }
        Root::Fixed { .. } => {}
    }
    s
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn builder_robot_in_a_caller_pipeline_follows_world_bit_for_bit() {
    for robot in ["cheetah", "walker", "quadruped", "humanoid"] {
        let m = model(robot);
        let mut world = World::new(m.clone(), Terrain::flat(), WorldOptions::default());
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let s0 = start_state(&world, &mut rng);
        world.set_state(&s0).unwrap();

        // The same insertion order as World: terrain first, then the robot.
        let mut caller = CallerWorld::new(&m);
        insert_terrain(&Terrain::flat(), m.data.contact.friction, &mut caller.bodies, &mut caller.colliders);
        let mut ours = caller.insert(m.clone());
        ours.set_state(&mut caller.bodies, &mut caller.multibody_joints, &s0).unwrap();

        let n_links = m.description.links.len();
        let (mut w1, mut w2) = (vec![Wrench::default(); n_links], vec![Wrench::default(); n_links]);
        let mut action = vec![0.0f32; m.action_dim()];
        let steps = 400;
        for step in 0..steps {
            if step % m.frame_skip() == 0 {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
                world.set_action(&action).unwrap();
                ours.set_action(&action).unwrap();
            }
            world.step_physics();
            caller.step(&mut ours);
            let view = ours.view(&caller.multibody_joints).unwrap();
            assert_eq!(bits(&world.qpos()), bits(&view.qpos()), "{robot}: qpos differs at step {step}");
            assert_eq!(bits(&world.qvel()), bits(&view.qvel()), "{robot}: qvel differs at step {step}");
            world.contact_wrenches(&mut w1);
            view.contact_wrenches(&caller.narrow_phase, &caller.colliders, m.data.physics.dt, &mut w2);
            assert_eq!(w1, w2, "{robot}: contact wrenches differ at step {step}");
        }
        let view = ours.view(&caller.multibody_joints).unwrap();
        println!(
            "{robot}: {steps} steps identical; torso x {:.3} z {:.3}",
            view.torso_pose().translation.x,
            view.torso_pose().translation.z
        );
    }
}

#[test]
fn a_robot_lands_on_the_callers_own_box() {
    // No terrain of ours: the only thing to stand on is the caller's box, its top at z = 0.2.
    let m = model("walker");
    let mut caller = CallerWorld::new(&m);
    let ground = caller.bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, 0.1)));
    let plinth = ColliderBuilder::cuboid(3.0, 3.0, 0.1).collision_groups(TERRAIN_GROUPS).build();
    let plinth = caller.colliders.insert_with_parent(plinth, ground, &mut caller.bodies);
    let mut walker = caller.insert(m.clone());
    let mut state = walker.view(&caller.multibody_joints).unwrap().state();
    let Root::Planar { z, .. } = m.root else { panic!("the walker is planar") };
    state.qpos[z] += 0.5;
    walker.set_state(&mut caller.bodies, &mut caller.multibody_joints, &state).unwrap();

    let mut touched = vec![false; m.description.links.len()];
    let mut ever = vec![false; touched.len()];
    for _ in 0..300 {
        caller.step(&mut walker);
        let view = walker.view(&caller.multibody_joints).unwrap();
        view.links_touching(&caller.narrow_phase, |c| c == plinth, &mut touched);
        ever.iter_mut().zip(&touched).for_each(|(e, t)| *e |= t);
    }
    let view = walker.view(&caller.multibody_joints).unwrap();
    let lowest = view.lowest_point();
    let names: Vec<&str> = (0..ever.len()).filter(|&l| ever[l]).map(|l| m.description.links[l].name.as_str()).collect();
    println!("walker on the caller's box: lowest point {lowest:.4} m, links that touched it {names:?}");
    assert!(!names.is_empty(), "nothing touched the caller's box");
    // Standing on the box (top at 0.2), not fallen through it to z = 0.
    assert!(lowest > 0.15, "the walker sank into the box: lowest point {lowest}");
    assert!(view.max_external_penetration(&caller.narrow_phase) < 0.05);
    let height = view.height_above(&caller.colliders, nalgebra::Point3::new(0.0, 0.0, 2.0), |_, _| true).unwrap();
    assert!((height - 1.8).abs() < 1e-4, "ray from z = 2 hits the box top at {height}");
}

#[test]
fn set_state_on_a_robot_that_moved_reads_back_exactly() {
    for robot in ["cheetah", "quadruped"] {
        let m = model(robot);
        let world = World::new(m.clone(), Terrain::flat(), WorldOptions::default());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let target = start_state(&world, &mut rng);
        let mut fresh = world;
        fresh.set_state(&target).unwrap();

        let mut caller = CallerWorld::new(&m);
        insert_terrain(&Terrain::flat(), m.data.contact.friction, &mut caller.bodies, &mut caller.colliders);
        let mut ours = caller.insert(m.clone());
        ours.set_action(&vec![0.7; m.action_dim()]).unwrap();
        for _ in 0..50 {
            caller.step(&mut ours);
        }
        ours.set_state(&mut caller.bodies, &mut caller.multibody_joints, &target).unwrap();
        let view = ours.view(&caller.multibody_joints).unwrap();
        assert_eq!(bits(&view.qpos()), bits(&fresh.qpos()), "{robot}: qpos after set_state");
        assert_eq!(bits(&view.qvel()), bits(&fresh.qvel()), "{robot}: qvel after set_state");
        assert!(ours.controls().iter().chain(ours.activations()).all(|&c| c == 0.0));
    }
}

#[test]
fn sets_without_the_robot_are_typed_errors() {
    let m = model("cheetah");
    let mut caller = CallerWorld::new(&m);
    let mut ours = caller.insert(m.clone());
    let mut other = CallerWorld::new(&m);
    let index = ours.handles().multibody;
    assert_eq!(ours.view(&other.multibody_joints).err(), Some(HandleError::Multibody(index)));
    assert_eq!(ours.before_step(&mut other.bodies, &other.multibody_joints), Err(HandleError::Multibody(index)));
    let state = ours.view(&caller.multibody_joints).unwrap().state();
    assert_eq!(
        ours.set_state(&mut other.bodies, &mut other.multibody_joints, &state),
        Err(StateError::Handles(HandleError::Multibody(index)))
    );
    let short = State { qpos: vec![0.0], qvel: vec![] };
    assert!(matches!(
        ours.set_state(&mut caller.bodies, &mut caller.multibody_joints, &short),
        Err(StateError::Dims { .. })
    ));
}

#[test]
fn an_embedding_program_builds_a_model_from_urdf_text_and_reads_links_by_name() {
    use cmsprl::prelude::*;
    // A model from the URDF's text is the model from its file: same joints, motors and warnings.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/walker.urdf");
    let text = std::fs::read_to_string(&path).unwrap();
    let from_text = RobotModel::from_urdf_text(&text, "walker", Some(RootKind::Planar)).unwrap();
    let from_file = RobotModel::from_urdf(&path, Some(RootKind::Planar), &PackagePath::default()).unwrap();
    assert_eq!(from_text.name, "walker");
    assert_eq!(from_text.joints, from_file.joints);
    assert_eq!(from_text.action_dim(), from_file.action_dim());
    assert_eq!(from_text.armature, from_file.armature);
    assert_eq!(from_text.warnings, from_file.warnings);
    // A malformed text is an error naming the robot, not a panic.
    let err = RobotModel::from_urdf_text("<robot name=\"x\"><link", "mine", None).unwrap_err().to_string();
    assert!(err.contains("mine.urdf"), "{err}");
    // Links by name read the same pose as by the description's index.
    let world = World::new(Arc::new(from_text), Terrain::flat(), WorldOptions::default());
    let d = &world.model().description;
    let foot = d.link_index("left_foot").or_else(|| d.links.last().map(|_| d.links.len() - 1)).unwrap();
    let name = d.links[foot].name.clone();
    assert_eq!(world.link_pose_by_name(&name), world.link_pose(foot));
    assert_eq!(world.link_pose_by_name("no such link"), None);
}
