//! Exact t-SNE on data whose structure is known: three well-separated Gaussian clusters in 10-D come
//! out as three separate groups in 2-D (checked by a nearest-centroid rule on the embedding, not by
//! looking at a picture), the same seed gives the same bits, and bad input is a typed error.

use cmsprl::report::tsne::{TsneConfig, TsneError, max_perplexity, tsne};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// `per` points around each of three centres 10 apart in 10-D, unit spread; the labels beside them.
fn clusters(per: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let centres: Vec<Vec<f64>> = (0..3).map(|c| (0..10).map(|d| if d == c { 10.0 } else { 0.0 }).collect()).collect();
    let (mut points, mut labels) = (Vec::new(), Vec::new());
    // Interleaved, so that the order of the input says nothing about the clusters.
    for _ in 0..per {
        for (c, centre) in centres.iter().enumerate() {
            points.push(centre.iter().map(|m| m + noise.sample(&mut rng)).collect());
            labels.push(c);
        }
    }
    (points, labels)
}

#[test]
fn three_separated_clusters_in_10d_stay_separated_in_2d() {
    let (points, labels) = clusters(60, 7);
    let t = std::time::Instant::now();
    let e = tsne(&points, &TsneConfig { perplexity: 20.0, seed: 1, ..TsneConfig::default() }).unwrap();
    println!("180 points, 1000 iterations: {:.2} s, KL {:.3}", t.elapsed().as_secs_f64(), e.kl_divergence);
    assert_eq!(e.points.len(), 180);
    assert!(e.kl_divergence.is_finite() && e.kl_divergence >= 0.0);
    // Centroid of each true cluster in the embedding, then every point to its nearest centroid.
    let mut centroids = [[0.0f64; 2]; 3];
    for (p, &l) in e.points.iter().zip(&labels) {
        centroids[l][0] += p[0] / 60.0;
        centroids[l][1] += p[1] / 60.0;
    }
    let nearest = |p: &[f64; 2]| {
        (0..3).min_by(|&a, &b| {
            let d = |c: usize| (p[0] - centroids[c][0]).powi(2) + (p[1] - centroids[c][1]).powi(2);
            d(a).total_cmp(&d(b))
        })
    };
    let right = e.points.iter().zip(&labels).filter(|(p, l)| nearest(p) == Some(**l)).count();
    let share = right as f64 / 180.0;
    println!("nearest-centroid accuracy {share:.3}");
    assert!(share >= 0.95, "only {right} of 180 points lie nearest their own cluster's centroid");
    // And the clusters are apart: each centroid is farther from the others than its points' spread.
    let spread = |c: usize| {
        let own: Vec<_> = e.points.iter().zip(&labels).filter(|(_, l)| **l == c).map(|(p, _)| p).collect();
        (own.iter().map(|p| (p[0] - centroids[c][0]).powi(2) + (p[1] - centroids[c][1]).powi(2)).sum::<f64>()
            / own.len() as f64)
            .sqrt()
    };
    for a in 0..3 {
        for b in a + 1..3 {
            let gap =
                ((centroids[a][0] - centroids[b][0]).powi(2) + (centroids[a][1] - centroids[b][1]).powi(2)).sqrt();
            assert!(
                gap > 2.0 * (spread(a) + spread(b)),
                "clusters {a} and {b}: gap {gap}, spreads {} {}",
                spread(a),
                spread(b)
            );
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_bits_and_another_seed_another_embedding() {
    let (points, _) = clusters(20, 3);
    let config = TsneConfig { perplexity: 10.0, iterations: 300, seed: 5, ..TsneConfig::default() };
    let a = tsne(&points, &config).unwrap();
    let b = tsne(&points, &config).unwrap();
    let bits = |e: &cmsprl::report::tsne::Embedding| {
        e.points.iter().flat_map(|p| [p[0].to_bits(), p[1].to_bits()]).collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.kl_divergence.to_bits(), b.kl_divergence.to_bits());
    // On one thread too: rows are computed in a fixed order whatever the pool.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let c = pool.install(|| tsne(&points, &config).unwrap());
    assert_eq!(bits(&a), bits(&c));
    let d = tsne(&points, &TsneConfig { seed: 6, ..config }).unwrap();
    assert_ne!(bits(&a), bits(&d));
}

#[test]
fn bad_perplexity_non_finite_and_empty_input_are_typed_errors() {
    let config = TsneConfig::default();
    assert_eq!(tsne::<Vec<f64>>(&[], &config).unwrap_err(), TsneError::Empty);
    let (points, _) = clusters(10, 1);
    // 30 points allow a perplexity below (30 − 1) / 3.
    let err = tsne(&points, &config).unwrap_err();
    assert!(matches!(err, TsneError::Perplexity { points: 30, .. }), "{err}");
    assert!(
        err.to_string().contains("30 points") && err.to_string().contains(&format!("{:.2}", max_perplexity(30))),
        "{err}"
    );
    let zero = TsneConfig { perplexity: 0.5, ..config.clone() };
    assert!(matches!(tsne(&points, &zero), Err(TsneError::Perplexity { .. })));
    let mut bad = points.clone();
    bad[17][4] = f64::INFINITY;
    let ok = TsneConfig { perplexity: 5.0, ..config };
    let err = tsne(&bad, &ok).unwrap_err();
    assert_eq!(err, TsneError::NonFinite { row: 17, col: 4, value: f64::INFINITY });
    assert!(err.to_string().contains("point 17") && err.to_string().contains("inf"), "{err}");
}
