//! The points that take part in an extraction: inside the crop box and not excluded by
//! annotation, with the maps between cloud indices and subset indices. The app and the dataset
//! batch both build their subset here, so both keep the same points.

use std::sync::Arc;

use super::crop::CropBox;
use crate::cloud::PointCloud;
use crate::error::Error;

/// Marks a cloud point outside the subset in [`Selection::subset_map`].
pub const NOT_KEPT: u32 = u32::MAX;

/// A subset of a cloud's points, and where each point went.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Cloud index → subset index, or [`NOT_KEPT`].
    subset_of: Arc<[u32]>,
    /// Subset index → cloud index, ascending.
    cloud_of: Arc<[u32]>,
    /// Points excluded by annotation (distinct, within the cloud).
    excluded_points: usize,
}

impl Selection {
    /// The points of `cloud` inside `crop` (bounds included) and not listed in `excluded`;
    /// `None` when that is every point (no crop and no exclusion), so callers use the cloud
    /// itself. Exclusions beyond the cloud are ignored (annotations are checked where they are
    /// read). Errors on an invalid crop box and when no point is left.
    pub fn new(
        cloud: &PointCloud,
        crop: Option<&CropBox>,
        excluded: &[u32],
    ) -> Result<Option<Selection>, Error> {
        if crop.is_none() && excluded.is_empty() {
            return Ok(None);
        }
        if let Some(c) = crop {
            c.validate()?;
        }
        let mut keep = vec![true; cloud.len()];
        let mut excluded_points = 0;
        for &i in excluded {
            if let Some(k) = keep.get_mut(i as usize)
                && *k
            {
                *k = false;
                excluded_points += 1;
            }
        }
        if let Some(c) = crop {
            for (k, p) in keep.iter_mut().zip(cloud.positions()) {
                *k &= c.contains(*p);
            }
        }
        let mut subset_of = Vec::with_capacity(keep.len());
        let mut cloud_of = Vec::new();
        for (i, &kept) in keep.iter().enumerate() {
            if kept {
                subset_of.push(cloud_of.len() as u32);
                cloud_of.push(i as u32);
            } else {
                subset_of.push(NOT_KEPT);
            }
        }
        if cloud_of.is_empty() {
            return Err(Error::Cloud {
                cloud: cloud.display_name(),
                message: "no point is left inside the crop box and outside the exclusions"
                    .to_owned(),
            });
        }
        Ok(Some(Selection {
            subset_of: subset_of.into(),
            cloud_of: cloud_of.into(),
            excluded_points,
        }))
    }

    /// How many points take part.
    pub fn len(&self) -> usize {
        self.cloud_of.len()
    }

    /// Never true: a selection holds at least one point.
    pub fn is_empty(&self) -> bool {
        self.cloud_of.is_empty()
    }

    /// How many points the annotation excluded.
    pub fn excluded_points(&self) -> usize {
        self.excluded_points
    }

    /// The subset index of cloud point `i`, or `None` when it does not take part.
    pub fn subset_index(&self, i: usize) -> Option<usize> {
        self.subset_of
            .get(i)
            .filter(|&&k| k != NOT_KEPT)
            .map(|&k| k as usize)
    }

    /// Cloud index → subset index ([`NOT_KEPT`] for points left out), one entry per cloud point.
    pub fn subset_map(&self) -> &Arc<[u32]> {
        &self.subset_of
    }

    /// Subset index → cloud index, ascending.
    pub fn cloud_indices(&self) -> &[u32] {
        &self.cloud_of
    }

    /// True for each cloud point that takes part.
    pub fn mask(&self) -> Vec<bool> {
        self.subset_of.iter().map(|&k| k != NOT_KEPT).collect()
    }

    /// The points that take part, as a cloud of their own (in cloud order).
    pub fn subset(&self, cloud: &PointCloud) -> PointCloud {
        cloud.select(&self.mask())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::CloudParts;

    fn line(n: usize) -> PointCloud {
        PointCloud::from_parts(CloudParts {
            positions: (0..n).map(|i| [i as f32, 0.0, 0.0]).collect(),
            grey: vec![0.5; n],
            ..CloudParts::default()
        })
        .unwrap()
    }

    #[test]
    fn every_point_kept_is_no_selection() {
        assert_eq!(Selection::new(&line(5), None, &[]).unwrap(), None);
    }

    #[test]
    fn crop_and_exclusions_combine_and_the_maps_invert_each_other() {
        let cloud = line(10);
        let crop = CropBox {
            min: [2.0, -1.0, -1.0],
            max: [7.0, 1.0, 1.0],
        };
        // 4 twice and 99 beyond the cloud: counted once, and not at all.
        let s = Selection::new(&cloud, Some(&crop), &[4, 4, 9, 99])
            .unwrap()
            .unwrap();
        assert_eq!(s.cloud_indices(), &[2, 3, 5, 6, 7]);
        assert_eq!(s.excluded_points(), 2);
        for (k, &i) in s.cloud_indices().iter().enumerate() {
            assert_eq!(s.subset_index(i as usize), Some(k));
        }
        assert_eq!(s.subset_index(4), None);
        assert_eq!(s.subset_index(0), None);
        assert_eq!(s.subset_index(1000), None);
        assert_eq!(s.subset_map().len(), cloud.len());
        let sub = s.subset(&cloud);
        assert_eq!(sub.len(), 5);
        assert_eq!(sub.positions()[2], [5.0, 0.0, 0.0]);
    }

    #[test]
    fn nothing_left_and_a_bad_box_are_errors() {
        let cloud = line(3);
        let e = Selection::new(&cloud, None, &[0, 1, 2]).unwrap_err();
        assert!(e.to_string().contains("no point is left"), "{e}");
        let inverted = CropBox {
            min: [1.0, 0.0, 0.0],
            max: [0.0, 0.0, 0.0],
        };
        let e = Selection::new(&cloud, Some(&inverted), &[]).unwrap_err();
        assert!(e.to_string().contains("min <= max"), "{e}");
    }
}
