//! Prints each discrete skill's encoder mean μ_z (its norm) and code tanh(μ_z) of a pre-trained
//! module, to see how far apart the skills' latent codes are.
//!
//! `cargo run --release --example skill_codes -- runs/<pretrain-run>`

use cmsprl::skills::PretrainedModule;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let run = std::env::args().nth(1).ok_or("usage: skill_codes runs/<pretrain-run>")?;
    let module = PretrainedModule::load(&std::path::Path::new(&run).join("motor_primitives"))?;
    let encoder = module.encoder.as_ref().ok_or("this module has no skill encoder (APS)")?;
    for (z, mu) in encoder.means().iter().enumerate() {
        let norm = mu.iter().map(|m| m * m).sum::<f32>().sqrt();
        let code: Vec<String> = mu.iter().map(|m| format!("{:+.3}", m.tanh())).collect();
        println!("z = {z}: |mu| = {norm:.4}  tanh(mu) = [{}]", code.join(", "));
    }
    Ok(())
}
