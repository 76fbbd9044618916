//! Euclidean cluster extraction (connected components of the "closer than a tolerance" graph),
//! as PCL's `EuclideanClusterExtraction`: after the planes are gone, the object is one cluster.

use super::Report;
use crate::cloud::PointCloud;
use crate::error::ParamError;
use crate::texture::Neighbourhoods;

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Clusters of point indices, largest first; points closer than `tolerance_m` share a cluster.
pub fn euclidean_clusters(
    cloud: &PointCloud,
    tolerance_m: f64,
) -> Result<Vec<Vec<usize>>, ParamError> {
    if !(tolerance_m.is_finite() && tolerance_m > 0.0) {
        return Err(ParamError::OutOfRange {
            name: "cluster tolerance_m",
            range: "a finite number > 0",
            value: tolerance_m,
        });
    }
    let n = cloud.len();
    let index = Neighbourhoods::build(cloud.positions(), 32)?;
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for i in 0..n {
        index.for_each_within(cloud.positions()[i], tolerance_m, |j, _| {
            if j > i {
                let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        });
    }
    let mut by_root: std::collections::HashMap<u32, Vec<usize>> = std::collections::HashMap::new();
    for i in 0..n {
        let r = find(&mut parent, i as u32);
        by_root.entry(r).or_default().push(i);
    }
    let mut clusters: Vec<Vec<usize>> = by_root.into_values().collect();
    clusters.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    Ok(clusters)
}

/// Keeps only the largest Euclidean cluster.
pub fn keep_largest_cluster(
    cloud: &PointCloud,
    tolerance_m: f64,
) -> Result<(PointCloud, Report), ParamError> {
    let clusters = euclidean_clusters(cloud, tolerance_m)?;
    let mut keep = vec![false; cloud.len()];
    if let Some(largest) = clusters.first() {
        for &i in largest {
            keep[i] = true;
        }
    }
    let out = cloud.select(&keep);
    let sizes: Vec<String> = clusters
        .iter()
        .take(5)
        .map(|c| c.len().to_string())
        .collect();
    let report = Report {
        step: "largest cluster".into(),
        before: cloud.len(),
        removed: cloud.len() - out.len(),
        detail: format!(
            "{} clusters at {tolerance_m} m, largest sizes {}",
            clusters.len(),
            sizes.join(", ")
        ),
    };
    Ok((out, report))
}
