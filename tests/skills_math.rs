//! The pieces of CMS-PRL against hand computations: h(z) for every Table 5 set (eq11), the SD
//! objective and its gradient against finite differences (eq8), r^z with a fixed discriminator
//! (eq13), the fusion reward (eq15), the discriminator learning separable skills (eq14), and APS's
//! k-NN particle entropy against a brute-force computation.

use cmsprl::nn::Matrix;
use cmsprl::skills::aps::knn_entropy_reward;
use cmsprl::skills::{ActivityParams, Discriminator, Method, SkillEncoder, fusion_reward};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const C: usize = 10;

#[test]
fn activity_matches_hand_values_for_every_table5_set() {
    let e = std::f64::consts::E;
    // Slope per unit z, from eq11 by hand: H k1 (e^{2D} − 1) / (k2 e^D), H = e / (9 (e² − 1)).
    let normal = 1.0 / 9.0;
    let mild_hd = 2.0 / 9.0;
    let mild_pd = e.sqrt() / (9.0 * (e + 1.0));
    for z in 0..C {
        let zf = z as f64;
        let expected = [
            ("severe-hd", if z == 0 { 0.0 } else { 1.0 }),
            ("mild-hd", (mild_hd * zf).min(1.0)),
            ("normal", normal * zf),
            ("mild-pd", mild_pd * zf),
            ("severe-pd", 0.0),
        ];
        for (name, want) in expected {
            let got = ActivityParams::preset(name).unwrap().h(z, C);
            assert!((got - want).abs() < 1e-12, "{name} h({z}) = {got}, expected {want}");
        }
    }
    // Spot values: mild HD saturates from z = 5 (2·5/9 > 1); mild PD tops out at √e/(e + 1).
    assert!((ActivityParams::MILD_HD.h(4, C) - 8.0 / 9.0).abs() < 1e-12);
    assert_eq!(ActivityParams::MILD_HD.h(5, C), 1.0);
    assert!((ActivityParams::MILD_PD.h(9, C) - 0.443_409).abs() < 1e-6);
}

#[test]
fn activity_is_monotone_under_normal_parameters() {
    for c in [2, 5, 10, 20] {
        let h: Vec<f64> = (0..c).map(|z| ActivityParams::NORMAL.h(z, c)).collect();
        assert!(h.windows(2).all(|w| w[1] > w[0]), "C = {c}: {h:?}");
        assert_eq!(h[0], 0.0);
        assert!((h[c - 1] - 1.0).abs() < 1e-12);
    }
}

#[test]
fn sd_objective_value_and_gradient_match_hand_and_finite_differences() {
    let mut enc = SkillEncoder::new(C, 7, 0.3, 3e-4, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    enc.set_sd_form(cmsprl::skills::SdForm::Printed);
    // Value: eq8 as printed, written out directly from the means.
    let mu = enc.means();
    let hat: Vec<Vec<f64>> = mu
        .iter()
        .map(|m| {
            let r = m.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt();
            m.iter().map(|&x| (x as f64).tanh() / r).collect()
        })
        .collect();
    let mut want = 0.0;
    for i in 0..C {
        for j in i + 1..C {
            want += hat[i].iter().zip(&hat[j]).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        }
    }
    let mut grad = vec![0.0; enc.learner().params().len()];
    let value = enc.sd_objective_and_grad(&mut grad);
    assert!((value - want).abs() < 1e-9 * want, "{value} vs {want}");
    assert_sd_gradient_matches_finite_differences(&mut enc, &grad);
}

/// Central differences of L(ξ) on every encoder parameter against the analytic `grad`.
fn assert_sd_gradient_matches_finite_differences(enc: &mut SkillEncoder, grad: &[f32]) {
    let h = 1e-3f32;
    for k in 0..grad.len() {
        let p0 = enc.learner().params()[k];
        enc.learner_mut().params_mut()[k] = p0 + h;
        let up = enc.sd_objective();
        enc.learner_mut().params_mut()[k] = p0 - h;
        let down = enc.sd_objective();
        enc.learner_mut().params_mut()[k] = p0;
        let fd = (up - down) / (2.0 * h as f64);
        let g = grad[k] as f64;
        assert!((fd - g).abs() < 2e-3 * (1.0 + g.abs()), "parameter {k}: analytic {g}, finite difference {fd}");
    }
}

#[test]
fn the_tanh_form_of_sd_has_its_gradient_and_spreads_codes_where_the_papers_shrinks_them() {
    use cmsprl::skills::SdForm;
    let code_norm = |enc: &SkillEncoder| {
        let means = enc.means();
        means.iter().map(|m| m.iter().map(|x| x.tanh().powi(2)).sum::<f32>().sqrt()).sum::<f32>() / means.len() as f32
    };
    let mut tanh_form = SkillEncoder::new(C, 7, 0.3, 1e-2, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    tanh_form.set_sd_form(SdForm::Tanh);
    let mut grad = vec![0.0; tanh_form.learner().params().len()];
    tanh_form.sd_objective_and_grad(&mut grad);
    assert_sd_gradient_matches_finite_differences(&mut tanh_form, &grad);
    // The unit form (Algorithm 1's "unit vectors") has its gradient too.
    let mut unit = SkillEncoder::new(C, 7, 0.3, 1e-2, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    unit.set_sd_form(SdForm::Unit);
    let mut unit_grad = vec![0.0; unit.learner().params().len()];
    unit.sd_objective_and_grad(&mut unit_grad);
    assert_sd_gradient_matches_finite_differences(&mut unit, &unit_grad);
    // 300 ascent steps: eq8 as printed shrinks the codes tanh(μ), the tanh form grows them.
    let mut paper = SkillEncoder::new(C, 7, 0.3, 1e-2, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    paper.set_sd_form(SdForm::Printed);
    let (paper0, tanh0) = (code_norm(&paper), code_norm(&tanh_form));
    for _ in 0..300 {
        paper.sd_step();
        tanh_form.sd_step();
    }
    assert!(code_norm(&paper) < 0.5 * paper0, "paper form: {} -> {}", paper0, code_norm(&paper));
    assert!(code_norm(&tanh_form) > 1.5 * tanh0, "tanh form: {} -> {}", tanh0, code_norm(&tanh_form));
}

#[test]
fn mi_reward_matches_a_hand_computation_with_a_fixed_discriminator() {
    // One linear layer 2 → 3: logits = x W + b with W columns (1, 0), (0, 1), (−1, −1), b = (0, 0.5, 0).
    let mut d = Discriminator::new(2, &[], 3, 3e-4, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    d.learner_mut().params_mut().copy_from_slice(&[1.0, 0.0, 0.0, 1.0, -1.0, -1.0, 0.0, 0.5, 0.0]);
    let x = Matrix::from_col_major(2, 2, vec![1.0, 0.0, 2.0, -1.0]); // rows (1, 2) and (0, −1)
    let mut r = Vec::new();
    d.mi_reward(&x, &[1, 2], &mut r);
    let log_q = |logits: [f64; 3], z: usize| logits[z] - logits.iter().map(|l| l.exp()).sum::<f64>().ln();
    let want0 = 3f64.ln() + log_q([1.0, 2.5, -3.0], 1);
    let want1 = 3f64.ln() + log_q([0.0, -0.5, 1.0], 2);
    assert!((r[0] as f64 - want0).abs() < 1e-6, "{} vs {want0}", r[0]);
    assert!((r[1] as f64 - want1).abs() < 1e-6, "{} vs {want1}", r[1]);
    assert_eq!(d.predict(&x), vec![1, 2]);
}

#[test]
fn fusion_reward_and_method_rewards_match_hand_values() {
    let (beta, h, r_m, r_z) = (0.5, 4.0 / 9.0, 2.0, -0.3);
    let want = 0.5 * (4.0 / 9.0) * 2.0 + 0.5 * -0.3;
    assert!((fusion_reward(beta, h, r_m, r_z) - want).abs() < 1e-12);
    assert_eq!(Method::CmsPrl.reward(beta, h, r_m, r_z), fusion_reward(beta, h, r_m, r_z));
    assert_eq!(Method::NoSd.reward(beta, h, r_m, r_z), fusion_reward(beta, h, r_m, r_z));
    assert_eq!(Method::NoActivityReward.reward(beta, h, r_m, r_z), 0.5 * -0.3);
    assert_eq!(Method::DiaynC.reward(beta, h, r_m, r_z), -0.3);
    // β = 0.25: three quarters r^z.
    assert!((fusion_reward(0.25, 1.0, 4.0, 2.0) - (1.0 + 1.5)).abs() < 1e-12);
}

#[test]
fn discriminator_separates_skills_on_separable_features() {
    let (skills, dim, batch) = (4usize, 6usize, 128usize);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let centres: Vec<Vec<f32>> =
        (0..skills).map(|_| (0..dim).map(|_| 2.0 * rng.sample::<f32, _>(StandardNormal)).collect()).collect();
    let draw = |rng: &mut ChaCha8Rng| {
        let z: Vec<usize> = (0..batch).map(|_| rng.random_range(0..skills)).collect();
        let mut x = Matrix::zeros(batch, dim);
        for (k, &zk) in z.iter().enumerate() {
            for j in 0..dim {
                x.set(k, j, centres[zk][j] + 0.3 * rng.sample::<f32, _>(StandardNormal));
            }
        }
        (x, z)
    };
    let mut d = Discriminator::new(dim, &[64, 64], skills, 1e-3, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let (x0, z0) = draw(&mut rng);
    let first = d.update(&x0, &z0);
    for _ in 0..300 {
        let (x, z) = draw(&mut rng);
        d.update(&x, &z);
    }
    let (x, z) = draw(&mut rng);
    let predicted = d.predict(&x);
    let accuracy = predicted.iter().zip(&z).filter(|(p, z)| p == z).count() as f64 / batch as f64;
    assert!(accuracy > 0.95, "held-out accuracy {accuracy} (first batch {:.2})", first.accuracy);
    let mut r = Vec::new();
    d.mi_reward(&x, &z, &mut r);
    let mean_r = r.iter().sum::<f32>() / batch as f32;
    assert!(mean_r > 0.9 * (skills as f32).ln(), "r^z approaches log C: {mean_r}");
}

#[test]
fn knn_entropy_matches_brute_force() {
    // A hand case: points 0, 1, 3 on a line, k = 1.
    let mut out = Vec::new();
    knn_entropy_reward(&[0.0, 1.0, 3.0], 1, 1, &mut out);
    assert_eq!(out, vec![2f32.ln(), 2f32.ln(), 3f32.ln()]);
    // Random points, k = 12 (APS's k), against sorting every distance.
    let (n, dim, k) = (40usize, 7usize, 12usize);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let x: Vec<f32> = (0..n * dim).map(|_| rng.sample(StandardNormal)).collect();
    knn_entropy_reward(&x, dim, k, &mut out);
    for i in 0..n {
        let mut d: Vec<f64> = (0..n)
            .filter(|&j| j != i)
            .map(|j| (0..dim).map(|c| (x[i * dim + c] as f64 - x[j * dim + c] as f64).powi(2)).sum::<f64>().sqrt())
            .collect();
        d.sort_by(f64::total_cmp);
        let want = (d[..k].iter().sum::<f64>() / k as f64).ln_1p();
        assert!((out[i] as f64 - want).abs() < 1e-5, "row {i}: {} vs {want}", out[i]);
    }
    // Fewer rows than k + 1: every other row is a neighbour.
    knn_entropy_reward(&x[..3 * dim], dim, k, &mut out);
    assert_eq!(out.len(), 3);
}
