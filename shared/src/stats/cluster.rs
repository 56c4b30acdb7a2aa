//! The standard error of a mean whose values come in clusters that need not be independent
//! within: a tuft's layers share its fibres, so W's cases of one tuft are correlated (the
//! issue-32 reference runs: docs/notes/2026-12-24-sequential-study.md).

use std::collections::BTreeMap;

/// How many distinct clusters `clusters` names.
pub fn cluster_count(clusters: &[u32]) -> usize {
    clusters.iter().collect::<std::collections::BTreeSet<_>>().len()
}

/// The SE of the mean of `values` with `clusters[i]` the cluster of `values[i]`, and the number
/// of clusters G: the cluster-robust (CR1) estimator √(G / (G − 1) · Σ_g (Σ_{i∈g} (x_i − x̄))²) / n
/// (the sandwich estimator of Cameron & Miller's practitioner's guide to cluster-robust
/// inference, 2015, with its small-sample factor G / (G − 1)), which for clusters of equal size
/// is the SE of the clusters' means. `None` below two clusters or when the lengths
/// differ.
pub fn cluster_se(values: &[f64], clusters: &[u32]) -> Option<(usize, f64)> {
    if values.len() != clusters.len() || values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let mut sums: BTreeMap<u32, f64> = BTreeMap::new();
    for (&x, &c) in values.iter().zip(clusters) {
        *sums.entry(c).or_default() += x - mean;
    }
    let g = sums.len();
    (g >= 2).then(|| {
        let ss: f64 = sums.values().map(|s| s * s).sum();
        (g, (g as f64 / (g as f64 - 1.0) * ss).sqrt() / n)
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_cluster_se_is_the_spread_of_the_clusters_means() {
        // Cluster means 1 and 3: their SD √2 over √2 clusters, 1.
        let (g, se) = cluster_se(&[1.0, 1.0, 3.0, 3.0], &[0, 0, 1, 1]).unwrap();
        assert_eq!(g, 2);
        assert!((se - 1.0).abs() < 1e-12, "{se}");
        // Equal cluster means: 0, whatever the spread within.
        assert!(cluster_se(&[0.0, 4.0, 1.0, 3.0], &[0, 0, 1, 1]).unwrap().1.abs() < 1e-12);
        // Five clusters of three: the SE of the five means.
        let v: Vec<f64> = (0..15).map(|i| f64::from(i / 3) * 2.0 + f64::from(i % 3)).collect();
        let c: Vec<u32> = (0..15).map(|i| i / 3).collect();
        let means: Vec<f64> = (0..5).map(|g| f64::from(g) * 2.0 + 1.0).collect();
        let s = crate::stats::Summary::of(&means);
        assert!((cluster_se(&v, &c).unwrap().1 - s.se.unwrap()).abs() < 1e-12);
        assert_eq!(cluster_se(&[1.0, 2.0], &[0, 0]), None);
        assert_eq!(cluster_se(&[1.0], &[0, 1]), None);
    }
}
