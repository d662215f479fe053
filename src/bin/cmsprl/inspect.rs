//! `inspect` (a robot, or a task for a robot) and `tasks` (the list of tasks).

use std::sync::Arc;

use cmsprl::robot::{JointKind, RobotModel, RootKind};
use cmsprl::task::{BUILTIN_TASKS, TaskSpec, make_env};

use crate::args::{BareUrdfArgs, CliResult};

#[derive(clap::Args)]
pub struct InspectArgs {
    /// A built-in robot (cheetah, walker, quadruped, humanoid), a companion .toml, a bare .urdf, or
    /// a MuJoCo .xml.
    #[arg(long)]
    pub robot: String,
    /// Also describe a task for this robot (its s^e dims and geometry).
    #[arg(long)]
    pub task: Option<String>,
    #[command(flatten)]
    pub bare: BareUrdfArgs,
    /// Write the companion derived from a bare .urdf or read from a MuJoCo .xml to this file, a
    /// starting point to edit.
    #[arg(long)]
    pub write_companion: Option<std::path::PathBuf>,
}

pub fn list_tasks() -> CliResult {
    println!("{:<8} {:>6} {:>9}  robots", "task", "s^e", "episode");
    for task in BUILTIN_TASKS {
        let robots = TaskSpec::robots_of(task)?;
        let model = Arc::new(RobotModel::load(&robots[0])?);
        let env = make_env(model, task, None)?;
        println!("{task:<8} {:>6} {:>9}  {}", env.task_features_dim(), env.horizon(), robots.join(", "));
    }
    Ok(())
}

pub fn inspect(args: InspectArgs) -> CliResult {
    let (robot, task) = (args.robot.as_str(), args.task.as_deref());
    if let Some(task) = task {
        if args.write_companion.is_some() {
            return Err("--write-companion describes a robot: give it without --task".into());
        }
        // Loaded as every run loads it: a bare file's --root, --actuation and meshes change its s.
        let model = Arc::new(args.bare.load(robot)?);
        let spec = TaskSpec::load(task, &model.name)?;
        let env = make_env(model.clone(), task, None)?;
        println!(
            "task {} ({}) for {robot}: s dim {}, s^e dim {}, action dim {}, {} control steps per episode",
            spec.name,
            spec.source.display(),
            env.obs_dim(),
            env.task_features_dim(),
            env.action_dim(),
            spec.episode_steps
        );
        println!("{:#?}", spec.kind);
        return Ok(());
    }
    if robot.ends_with(".urdf")
        && let Some(out) = &args.write_companion
    {
        // Written before the model is checked, so a robot that does not load yet has a file to edit;
        // its `urdf` is absolute unless the companion sits beside the URDF.
        let urdf = std::path::Path::new(robot);
        let description = cmsprl::robot::load_urdf_with(urdf, &args.bare.packages())?;
        let beside = out.parent().map(|p| p.canonicalize().ok()) == urdf.parent().map(|p| p.canonicalize().ok());
        let named = if beside {
            urdf.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        } else {
            urdf.canonicalize().map_err(|e| format!("{robot}: {e}"))?.display().to_string()
        };
        let mut data = cmsprl::robot::ModelData::derived(&description, &named, args.bare.root.map(RootKind::from));
        data.actuation = args.bare.actuation.and_then(|a| a.data());
        std::fs::write(out, data.to_toml()).map_err(|e| format!("{}: {e}", out.display()))?;
        println!("wrote the derived companion to {}", out.display());
    }
    if args.write_companion.is_some() && !robot.ends_with(".urdf") && !robot.ends_with(".xml") {
        return Err(format!(
            "--write-companion is for a bare .urdf or a MuJoCo .xml; {robot} has its companion already"
        )
        .into());
    }
    let m = args.bare.load(robot)?;
    if let Some(out) = &args.write_companion
        && robot.ends_with(".xml")
    {
        // An MJCF file's companion is what the reader made of it (gears, servos, home, fall rule),
        // naming the .xml by its absolute path unless it sits beside it, as for a URDF.
        let xml = std::path::Path::new(robot);
        let beside = out.parent().map(|p| p.canonicalize().ok()) == xml.parent().map(|p| p.canonicalize().ok());
        let mut data = m.data.clone();
        data.urdf = if beside {
            xml.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        } else {
            xml.canonicalize().map_err(|e| format!("{robot}: {e}"))?.display().to_string()
        };
        std::fs::write(out, data.to_toml()).map_err(|e| format!("{}: {e}", out.display()))?;
        println!("wrote the companion read from {robot} to {}", out.display());
    }
    println!("robot {} ({})", m.name, m.source.display());
    for w in m.all_warnings() {
        println!("warning: {w}");
    }
    print_description(&m.description);
    println!("root: {:?}", m.data.root.kind);
    println!(
        "degrees of freedom: {} (root {}, joints {})",
        m.root_qvel_dim() + m.joints.len(),
        m.root_qvel_dim(),
        m.joints.len()
    );
    println!("actuators ({}):", m.action_dim());
    for a in &m.actuators {
        match a {
            cmsprl::robot::Actuator::Motor { name, joint, gear, velocity_limit } => {
                let limit = velocity_limit.map_or(String::new(), |v| format!(" no-load speed {v}"));
                println!("  {name:<22} motor  joint {:<18} gear {gear}{limit}", m.joint_name(*joint))
            }
            cmsprl::robot::Actuator::Servo { name, joints, gain, ctrl_range, .. } => {
                let js: Vec<String> = joints.iter().map(|(j, c)| format!("{c}*{}", m.joint_name(*j))).collect();
                println!("  {name:<22} servo  {} gain {gain} range {ctrl_range:?}", js.join(" + "))
            }
            cmsprl::robot::Actuator::Pd {
                name,
                joint,
                stiffness,
                damping,
                home,
                action_scale,
                effort_limit,
                velocity_limit,
            } => {
                let limit = velocity_limit.map_or(String::new(), |v| format!(" no-load speed {v}"));
                println!(
                    "  {name:<22} pd     joint {:<18} kp {stiffness} kd {damping} target {home} ± {action_scale} \
                     torque limit {effort_limit}{limit}",
                    m.joint_name(*joint)
                )
            }
        }
    }
    println!(
        "physics dt {} s, control interval {} s ({} physics steps), solver iterations {}",
        m.data.physics.dt,
        m.data.physics.control_interval,
        m.frame_skip(),
        m.data.physics.solver_iterations
    );
    println!(
        "observation dim {} (qpos {}, qvel {}, contact wrenches 6 x {} bodies)",
        m.obs_dim(),
        m.root_qpos_obs_dim() + m.joints.len(),
        m.root_qvel_dim() + m.joints.len(),
        m.bodies.len()
    );
    Ok(())
}

fn print_description(d: &cmsprl::robot::RobotDescription) {
    println!("links ({}), total mass {:.4} kg:", d.links.len(), d.total_mass());
    for l in &d.links {
        let mass = l.inertial.as_ref().map_or("massless".to_string(), |i| format!("{:.5} kg", i.mass));
        println!("  {:<34} {:>12}  {} collision shape(s)", l.name, mass, l.collisions.len());
    }
    println!("joints ({}):", d.joints.len());
    for j in &d.joints {
        let range = j.limits.map_or(String::from("unlimited"), |[lo, hi]| format!("[{lo:.4}, {hi:.4}]"));
        let kind = match j.kind {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Floating => "floating",
        };
        println!(
            "  {:<22} {:<10} {} -> {}  axis {:?}  range {range}  damping {}",
            j.name,
            kind,
            d.links[j.parent].name,
            d.links[j.child].name,
            j.axis.as_slice(),
            j.damping
        );
    }
}
