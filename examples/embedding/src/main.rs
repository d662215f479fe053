//! `cargo run --release -p cmsprl-embedding [steps] [seed]`: trains cmsprl's SAC on the reacher of
//! this crate (an outside user's environment) and prints its mean return beside a random policy's.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<u64>());
    let steps = args.next().transpose()?.unwrap_or(10_000);
    let seed = args.next().transpose()?.unwrap_or(0);
    let (trained, random) = cmsprl_embedding::train_reacher(steps, seed)?;
    println!(
        "reacher, {steps} steps, seed {seed}: mean return {:.2} (random policy {:.2}), minus the fingertip's distance to the target summed over 50 steps",
        trained.mean_return, random.mean_return
    );
    Ok(())
}
