//! Tip contacts against a measured cloud, auto-grasp, and the pseudo-tactile readout.
//!
//! A tip (an RH8D fingertip, or any robot's tip link, see [`mod@super::tips`]) touches through its
//! pad: the first sphere among the link's collision elements (a [`DEFAULT_PAD_RADIUS_M`] sphere
//! at the link origin when there is none). A tip touches the object when the gap between the
//! pad's surface and the nearest cloud point is at most the tolerance; the contact point is that
//! nearest point.

use super::actuators::{ActuatorMap, ActuatorUnits, FINGERS, Finger};
use super::drive::Drive;
use super::error::HandError;
use super::kinematics::forward;
use super::model::{RobotModel, Shape};
use super::pose::Pose;
use super::recording::{Metadata, Recording, Sample, WristPose};
use super::solid::UprightSolid;
use super::tips::Tip;
use crate::PointCloud;
use crate::texture::{Classification, Features, Neighbourhoods};

/// Radius of the pad sphere used when a fingertip link has no collision sphere.
pub const DEFAULT_PAD_RADIUS_M: f64 = 0.008;

/// A tip's pad: a sphere fixed in a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Pad {
    /// The RH8D finger, when the tip is one of its fingertips.
    pub finger: Option<Finger>,
    /// What the tip is called: the finger's name, else the link's.
    pub label: String,
    /// The tip link.
    pub link: usize,
    /// Centre in the link frame.
    pub centre_link: [f64; 3],
    /// Radius.
    pub radius_m: f64,
}

/// The pads of the tips found automatically: an RH8D's fingertips, any other robot's tips.
pub fn pads(model: &RobotModel) -> Vec<Pad> {
    pads_for(model, &super::tips::find_tips(model))
}

/// The pads of these tips.
pub fn pads_for(model: &RobotModel, tips: &[Tip]) -> Vec<Pad> {
    tips.iter()
        .map(|tip| {
            let sphere = model.links[tip.link]
                .collisions
                .iter()
                .find_map(|g| match g.shape {
                    Shape::Sphere { radius_m } => Some((g.origin.translation, radius_m)),
                    _ => None,
                });
            let (centre_link, radius_m) = sphere.unwrap_or(([0.0; 3], DEFAULT_PAD_RADIUS_M));
            Pad {
                finger: tip.finger,
                label: tip.label(model),
                link: tip.link,
                centre_link,
                radius_m,
            }
        })
        .collect()
}

/// Parameters of the contact search and the readout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// A pad within this gap of the cloud touches it.
    pub tolerance_m: f64,
    /// Radius of the contact patch for the readout.
    pub patch_radius_m: f64,
    /// Cells per side of the tactile image.
    pub image_cells: usize,
    /// Side of the tactile image, metres.
    pub image_side_m: f64,
}

impl Default for ContactParams {
    /// 1 mm tolerance, 5 mm patch, 32 × 32 cells over 20 mm.
    fn default() -> Self {
        ContactParams {
            tolerance_m: 0.001,
            patch_radius_m: 0.005,
            image_cells: 32,
            image_side_m: 0.02,
        }
    }
}

/// The object: its cloud, a search structure and, optionally, texture results for the readout.
pub struct Object<'a> {
    /// The cloud, cloud frame.
    pub cloud: &'a PointCloud,
    /// Neighbourhood search over its points.
    pub search: &'a Neighbourhoods<'a>,
    /// Per-point features, if computed.
    pub features: Option<&'a Features>,
    /// Texture labels, if classified.
    pub labels: Option<&'a Classification>,
    /// The object's shape where the cloud does not see it, when known: pads sinking into it
    /// count as sinking into the object.
    pub solid: Option<UprightSolid>,
}

impl<'a> Object<'a> {
    /// An object known by its geometry only (no texture results: readouts without them).
    pub fn geometric(cloud: &'a PointCloud, search: &'a Neighbourhoods<'a>) -> Self {
        Object {
            cloud,
            search,
            features: None,
            labels: None,
            solid: None,
        }
    }

    /// Distance from `p` (cloud frame) to the object: to its nearest cloud point, or to its solid
    /// where that is nearer (negative inside the solid).
    pub(crate) fn distance_m(&self, p: [f64; 3]) -> Option<f64> {
        let (_, d) = self.nearest(p)?;
        Some(match &self.solid {
            Some(solid) => d.min(solid.signed_distance_m(p)),
            None => d,
        })
    }

    /// Nearest cloud point to `p` (cloud frame) and its distance.
    pub(crate) fn nearest(&self, p: [f64; 3]) -> Option<(usize, f64)> {
        let q = p.map(|c| c as f32);
        self.search.nearest_one(q).map(|(i, _)| {
            let c = self.cloud.positions()[i];
            let d = (0..3)
                .map(|k| (f64::from(c[k]) - p[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            (i, d)
        })
    }
}

/// The tactile image of a contact: the patch seen from the finger, on the tangent plane.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TactileImage {
    /// Cells per side.
    pub cells: usize,
    /// Side length, metres.
    pub side_m: f64,
    /// Height along the surface normal (towards the finger) per cell, row major, metres: the
    /// cloud resampled between its points; NaN beyond them.
    #[serde(serialize_with = "nan_as_null")]
    pub height_m: Vec<f64>,
    /// Whether the cell is texture: at least half its weight comes from texture points.
    pub texture: Vec<bool>,
}

fn nan_as_null<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        if x.is_finite() {
            seq.serialize_element(x)?
        } else {
            seq.serialize_element(&Option::<f64>::None)?
        }
    }
    seq.end()
}

/// Pseudo-tactile information at a contact.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Readout {
    /// Points in the patch.
    pub patch_points: usize,
    /// Fraction of them that are texture points (None without labels).
    pub texture_fraction: Option<f64>,
    /// Mean abs_ny over the patch (None without features).
    pub mean_abs_ny: Option<f64>,
    /// Mean grey variance over the patch (None without features).
    pub mean_variance: Option<f64>,
    /// Unit surface normal used for the image, cloud frame, pointing towards the finger.
    pub normal: [f64; 3],
    /// The tactile image.
    pub image: TactileImage,
}

/// One tip's first contact.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Contact {
    /// The RH8D finger, when the tip is one of its fingertips.
    pub finger: Option<Finger>,
    /// The tip: the finger's name, else its link's.
    pub tip: String,
    /// Time of first contact, seconds.
    pub time_s: f64,
    /// Index of the contact point in the cloud.
    pub point_index: usize,
    /// Contact point, cloud frame.
    pub point_cloud: [f64; 3],
    /// Contact point, wrist frame.
    pub point_wrist: [f64; 3],
    /// Gap between the pad's surface and the point (negative: the pad penetrates).
    pub distance_m: f64,
    /// The deepest the pad's sphere overlaps the nearest cloud point, or the object's solid when
    /// it has one, at any moment of the recording, first contact or after (0 when it never
    /// does). A cloud alone has no inside, so without a solid the overlap is at most the pad's
    /// radius, reached when the pad's centre is on the surface.
    pub max_penetration_m: f64,
    /// Pseudo-tactile readout.
    pub readout: Readout,
}

/// Slack on a distance bound, metres, for the rounding of the distances it is made of.
const BOUND_SLACK_M: f64 = 1e-9;

/// A lower bound on the gap between a pad of `radius_m` centred at `c` and the cloud, from its
/// last query (centred at `at`, `d` from its nearest point): the distance falls no faster than
/// the pad moves (the triangle inequality).
fn gap_bound(known: Option<([f64; 3], f64)>, c: [f64; 3], radius_m: f64) -> Option<f64> {
    known.map(|(at, d)| {
        let moved = sub(c, at);
        d - dot(moved, moved).sqrt() - radius_m - BOUND_SLACK_M
    })
}

/// Pad centres of every pad in the wrist frame for one sample's values.
fn pad_centres(
    model: &RobotModel,
    drive: &Drive,
    pads: &[Pad],
    values: &[f64],
    units: ActuatorUnits,
) -> Result<Vec<[f64; 3]>, HandError> {
    let values = drive.joint_values(model, values, units)?;
    let poses = forward(model, &values);
    Ok(pads
        .iter()
        .map(|p| poses[p.link].transform_point(p.centre_link))
        .collect())
}

/// Finds each pad's first contact along a recording (of the RH8D's actuators or of the robot's
/// joints), and for the others their closest approach. Between samples the values are
/// interpolated in steps small enough that no pad moves more than the tolerance.
pub fn search_contacts(
    model: &RobotModel,
    recording: &Recording,
    object: &Object<'_>,
    params: &ContactParams,
    pads: &[Pad],
) -> Result<ContactSearch, HandError> {
    search_contacts_with(model, recording, object, params, pads, true)
}

/// The contact search; `misses` asks for the closest approach of the pads that do not touch
/// (without it `misses` is empty, and a pad far from the object is measured only when it may
/// touch).
pub(crate) fn search_contacts_with(
    model: &RobotModel,
    recording: &Recording,
    object: &Object<'_>,
    params: &ContactParams,
    pads: &[Pad],
    misses: bool,
) -> Result<ContactSearch, HandError> {
    let drive = Drive::for_recording(model, recording)?;
    let units = recording.metadata.units;
    let mut found: Vec<Option<Contact>> = vec![None; pads.len()];
    let mut closest: Vec<Option<Miss>> = vec![None; pads.len()];
    // Per pad, the deepest its sphere reaches past the nearest cloud point, at any step.
    let mut deepest = vec![0.0f64; pads.len()];
    // Per pad, its last queried cloud distance and where: the distance falls no faster than the
    // pad moves (the triangle inequality), which bounds it until the next query.
    let mut known: Vec<Option<([f64; 3], f64)>> = vec![None; pads.len()];
    let mut previous: Option<Vec<[f64; 3]>> = None;
    let samples = &recording.samples;
    // Pad centres in the cloud frame, with the wrist pose they were placed by.
    let place = |values: &[f64], wrist: &WristPose| -> Result<(Vec<[f64; 3]>, Pose), HandError> {
        let t_cloud_wrist = wrist.pose();
        let centres = pad_centres(model, &drive, pads, values, units)?
            .into_iter()
            .map(|c| t_cloud_wrist.transform_point(c))
            .collect();
        Ok((centres, t_cloud_wrist))
    };
    for (i, sample) in samples.iter().enumerate() {
        let (centres, t_sample) = place(recording.channels(sample), &recording.wrist_of(sample))?;
        // Sub-steps from the previous sample so that pads move at most the tolerance per step.
        let steps = match (&previous, i) {
            (Some(prev), i) if i > 0 => {
                let moved = prev
                    .iter()
                    .zip(&centres)
                    .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
                    .fold(0.0, f64::max);
                ((moved / params.tolerance_m.max(1e-6)).ceil() as usize).clamp(1, 10_000)
            }
            _ => 1,
        };
        for s in 1..=steps {
            let (time_s, (centres_now, t_cloud_wrist)) = if steps == 1 || i == 0 {
                (sample.time_s, (centres.clone(), t_sample))
            } else {
                let f = s as f64 / steps as f64;
                let a = &samples[i - 1];
                let values: Vec<f64> = recording
                    .channels(a)
                    .iter()
                    .zip(recording.channels(sample))
                    .map(|(a, b)| a + (b - a) * f)
                    .collect();
                let wrist = recording.wrist_of(a).lerp(&recording.wrist_of(sample), f);
                (
                    a.time_s + (sample.time_s - a.time_s) * f,
                    place(&values, &wrist)?,
                )
            };
            for (k, pad) in pads.iter().enumerate() {
                let c_cloud = centres_now[k];
                // A pad whose distance bound cannot touch, beat its closest approach or sink
                // deeper than before is not queried; the solid is cheap and always measured.
                let solid_gap = object
                    .solid
                    .map(|s| s.signed_distance_m(c_cloud) - pad.radius_m);
                if let Some(bound) = gap_bound(known[k], c_cloud, pad.radius_m) {
                    let needed = if found[k].is_some() {
                        bound < -deepest[k]
                    } else {
                        bound <= params.tolerance_m
                            || misses && closest[k].as_ref().is_none_or(|m| bound < m.closest_gap_m)
                    };
                    if !needed {
                        if let Some(g) = solid_gap {
                            deepest[k] = deepest[k].max(-g);
                        }
                        continue;
                    }
                }
                let Some((index, d)) = object.nearest(c_cloud) else {
                    return Err(HandError::EmptyCloud);
                };
                known[k] = Some((c_cloud, d));
                let gap = d - pad.radius_m;
                let depth = -solid_gap.map_or(gap, |g| gap.min(g));
                deepest[k] = deepest[k].max(depth);
                if found[k].is_some() {
                    continue;
                }
                if misses && closest[k].as_ref().is_none_or(|m| gap < m.closest_gap_m) {
                    closest[k] = Some(Miss {
                        finger: pad.finger,
                        tip: pad.label.clone(),
                        closest_gap_m: gap,
                        time_s,
                        max_penetration_m: 0.0,
                    });
                }
                if gap <= params.tolerance_m {
                    let p = object.cloud.positions()[index].map(f64::from);
                    found[k] = Some(Contact {
                        finger: pad.finger,
                        tip: pad.label.clone(),
                        time_s,
                        point_index: index,
                        point_cloud: p,
                        point_wrist: t_cloud_wrist.inverse().transform_point(p),
                        distance_m: gap,
                        max_penetration_m: 0.0,
                        readout: readout(object, index, c_cloud, params),
                    });
                }
            }
        }
        previous = Some(centres);
    }
    for (contact, depth) in found.iter_mut().zip(&deepest) {
        if let Some(c) = contact {
            c.max_penetration_m = *depth;
        }
    }
    let misses = found
        .iter()
        .zip(closest)
        .zip(&deepest)
        .filter(|((f, _), _)| f.is_none())
        .filter_map(|((_, m), depth)| {
            m.map(|m| Miss {
                max_penetration_m: *depth,
                ..m
            })
        })
        .collect();
    Ok(ContactSearch {
        contacts: found.into_iter().flatten().collect(),
        misses,
    })
}

/// Finds the first contact of each tip found automatically along a recording (see
/// [`search_contacts`]).
pub fn find_contacts(
    model: &RobotModel,
    recording: &Recording,
    object: &Object<'_>,
    params: &ContactParams,
) -> Result<Vec<Contact>, HandError> {
    search_contacts(model, recording, object, params, &pads(model)).map(|s| s.contacts)
}

/// A tip that never touches along a recording, and how close it came.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Miss {
    /// The RH8D finger, when the tip is one of its fingertips.
    pub finger: Option<Finger>,
    /// The tip: the finger's name, else its link's.
    pub tip: String,
    /// Smallest gap between its pad's surface and the cloud over the recording.
    pub closest_gap_m: f64,
    /// When that gap was reached, seconds.
    pub time_s: f64,
    /// The deepest its pad enters the object's solid at any moment (0 when the object has no
    /// solid or the pad never enters it): a pad can pass through a side the cloud does not see.
    pub max_penetration_m: f64,
}

/// Every finger's outcome along a recording: first contacts, and the closest approach of the
/// fingers that never touch.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContactSearch {
    /// Fingers that touch, in pad order.
    pub contacts: Vec<Contact>,
    /// Fingers that do not, in pad order.
    pub misses: Vec<Miss>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalise(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(a, a).sqrt();
    (n > 1e-12).then(|| a.map(|c| c / n))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Half the diagonal of the tactile image: every point the readout can use lies this close.
pub fn readout_reach_m(params: &ContactParams) -> f64 {
    (params.image_side_m / 2.0 * std::f64::consts::SQRT_2).max(params.patch_radius_m)
}

/// The readout at cloud point `index`, seen from a pad centred at `pad_cloud`.
pub fn readout(
    object: &Object<'_>,
    index: usize,
    pad_cloud: [f64; 3],
    params: &ContactParams,
) -> Readout {
    let q = object.cloud.positions()[index];
    let mut near = Vec::new();
    object
        .search
        .for_each_within(q, readout_reach_m(params), |j, _| near.push(j));
    readout_from(
        object.cloud,
        object.features,
        object.labels,
        index,
        pad_cloud,
        params,
        &near,
    )
}

/// The readout from an explicit list of nearby points (at least those within
/// [`readout_reach_m`] of the contact), for callers that keep the neighbours and re-read the
/// features and labels as they change.
pub fn readout_from(
    cloud: &PointCloud,
    features: Option<&Features>,
    labels: Option<&Classification>,
    index: usize,
    pad_cloud: [f64; 3],
    params: &ContactParams,
    near: &[usize],
) -> Readout {
    readout_mapped(
        cloud,
        Measured {
            features,
            labels,
            feature_of: None,
        },
        index,
        pad_cloud,
        params,
        near,
    )
}

/// Features and labels of a cloud, computed on all of its points or on a subset of them (a
/// crop box, annotation exclusions).
#[derive(Debug, Clone, Copy, Default)]
pub struct Measured<'a> {
    /// Features, indexed like `feature_of` says.
    pub features: Option<&'a Features>,
    /// Labels, indexed like the features.
    pub labels: Option<&'a Classification>,
    /// Cloud index → feature index, [`NOT_MEASURED`] for points that took no part; `None`
    /// when the features cover the whole cloud in its order.
    pub feature_of: Option<&'a [u32]>,
}

/// The entry of [`Measured::feature_of`] for a point that took no part in the extraction.
pub const NOT_MEASURED: u32 = u32::MAX;

impl Measured<'_> {
    fn index(&self, i: usize) -> Option<usize> {
        match self.feature_of {
            None => Some(i),
            Some(map) => map
                .get(i)
                .filter(|&&j| j != NOT_MEASURED)
                .map(|&j| j as usize),
        }
    }
}

/// [`readout_from`] for features computed on part of the cloud: the patch's geometry comes
/// from every cloud point, its texture figures from the points that took part.
pub fn readout_mapped(
    cloud: &PointCloud,
    measured: Measured<'_>,
    index: usize,
    pad_cloud: [f64; 3],
    params: &ContactParams,
    near: &[usize],
) -> Readout {
    let Measured {
        features, labels, ..
    } = measured;
    let positions = cloud.positions();
    let p = positions[index].map(f64::from);
    let towards_pad = normalise(sub(pad_cloud, p)).unwrap_or([0.0, 1.0, 0.0]);
    let normal = features
        .zip(measured.index(index))
        .filter(|(f, k)| !f.degenerate[*k])
        .map(|(f, k)| f.normals[k].map(f64::from))
        .and_then(normalise)
        .map_or(towards_pad, |n| {
            if dot(n, towards_pad) < 0.0 {
                n.map(|c| -c)
            } else {
                n
            }
        });
    // Tangent basis: any unit vector orthogonal to the normal, then their cross product.
    let helper = if normal[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let u = normalise(cross(helper, normal)).unwrap_or([1.0, 0.0, 0.0]);
    let v = cross(normal, u);
    let cells = params.image_cells.max(1);
    let half = params.image_side_m / 2.0;
    // Points on the tangent plane (a, b), their height along the normal and texture flag.
    let mut seen: Vec<ImageSample> = Vec::new();
    let (mut patch, mut texture, mut abs_ny, mut variance) = (0usize, 0usize, 0.0, 0.0);
    // Points of the patch that took part in the extraction: the texture figures' denominator.
    let mut measured_points = 0usize;
    for &j in near {
        let d = sub(positions[j].map(f64::from), p);
        let k = measured.index(j);
        if dot(d, d).sqrt() <= params.patch_radius_m {
            patch += 1;
            if let Some(k) = k {
                measured_points += 1;
                if let Some(l) = labels {
                    texture += usize::from(l.texture[k]);
                }
                if let Some(f) = features {
                    abs_ny += f64::from(f.abs_ny[k]);
                    variance += f64::from(f.variance[k]);
                }
            }
        }
        let (a, b, h) = (dot(d, u), dot(d, v), dot(d, normal));
        // A margin beyond the image, so that the edge cells interpolate from both sides.
        if a.abs() <= half * 1.25 && b.abs() <= half * 1.25 {
            seen.push(ImageSample {
                a,
                b,
                h,
                texture: k.is_some_and(|k| labels.is_some_and(|l| l.texture[k])),
            });
        }
    }
    let (height_m, tex) = height_field(&seen, cells, params.image_side_m);
    let n = measured_points.max(1) as f64;
    // A patch wholly outside the measured points has no texture figures.
    let any = measured.feature_of.is_none() || measured_points > 0;
    Readout {
        patch_points: patch,
        texture_fraction: labels.filter(|_| any).map(|_| texture as f64 / n),
        mean_abs_ny: features.filter(|_| any).map(|_| abs_ny / n),
        mean_variance: features.filter(|_| any).map(|_| variance / n),
        normal,
        image: TactileImage {
            cells,
            side_m: params.image_side_m,
            height_m,
            texture: tex,
        },
    }
}

/// A cloud point seen on a contact's tangent plane.
struct ImageSample {
    /// Coordinates on the plane, metres.
    a: f64,
    b: f64,
    /// Height along the normal, metres.
    h: f64,
    /// A texture point.
    texture: bool,
}

/// Resamples the points onto `cells × cells` cells over `side_m`: each cell's height is the
/// Gaussian-weighted mean of the points within two point spacings of its centre (the spacing
/// estimated from how many points fall in the image), NaN beyond the points; it is texture
/// when the weighted share of texture points there is at least half.
fn height_field(samples: &[ImageSample], cells: usize, side_m: f64) -> (Vec<f64>, Vec<bool>) {
    let half = side_m / 2.0;
    let cell = side_m / cells as f64;
    let inside = samples
        .iter()
        .filter(|s| s.a.abs() <= half && s.b.abs() <= half)
        .count()
        .max(1);
    let spacing = (side_m / (inside as f64).sqrt()).max(cell);
    let sigma = 0.5 * spacing;
    let reach = 2.0 * spacing;
    let mut height_m = vec![f64::NAN; cells * cells];
    let mut texture = vec![false; cells * cells];
    for row in 0..cells {
        for col in 0..cells {
            let ca = -half + (col as f64 + 0.5) * cell;
            let cb = -half + (row as f64 + 0.5) * cell;
            let (mut w_sum, mut h_sum, mut t_sum) = (0.0, 0.0, 0.0);
            for s in samples {
                let d2 = (s.a - ca).powi(2) + (s.b - cb).powi(2);
                if d2 > reach * reach {
                    continue;
                }
                let w = (-d2 / (2.0 * sigma * sigma)).exp();
                w_sum += w;
                h_sum += w * s.h;
                t_sum += if s.texture { w } else { 0.0 };
            }
            if w_sum > 0.0 {
                let at = row * cells + col;
                height_m[at] = h_sum / w_sum;
                texture[at] = t_sum >= 0.5 * w_sum;
            }
        }
    }
    (height_m, texture)
}

/// Closes the chosen fingers from `start` (actuator values in radians) until each touches the
/// object, and returns the motion as a recording of `samples` steps over `duration_s`. Ring and
/// little share an actuator: it stops when the first of the chosen two touches.
#[allow(clippy::too_many_arguments)]
pub fn auto_grasp(
    model: &RobotModel,
    object: &Object<'_>,
    metadata: Metadata,
    start: [f64; 8],
    fingers: &[Finger],
    params: &ContactParams,
    samples: usize,
    duration_s: f64,
) -> Result<Recording, HandError> {
    let map = ActuatorMap::for_model(model)?;
    let all_pads = pads(model);
    let t_cloud_wrist = metadata.t_cloud_wrist.pose();
    let actuator_of = |f: Finger| match f {
        Finger::Thumb => 4,
        Finger::Index => 5,
        Finger::Middle => 6,
        Finger::Ring | Finger::Little => 7,
    };
    let mut stop = start;
    let mut closing: Vec<usize> = fingers.iter().map(|&f| actuator_of(f)).collect();
    closing.sort_unstable();
    closing.dedup();
    for &k in &closing {
        let (lo, hi) = map.actuators[k].limits;
        let driven: Vec<&Pad> = all_pads
            .iter()
            .filter(|p| {
                p.finger
                    .is_some_and(|f| fingers.contains(&f) && actuator_of(f) == k)
            })
            .collect();
        // Centres of the pads this actuator drives at actuator value q, cloud frame.
        let centres = |q: f64| -> Result<Vec<[f64; 3]>, HandError> {
            let mut acts = start;
            acts[k] = q;
            let values = map.joint_values(model, &acts, ActuatorUnits::Rad)?;
            let poses = forward(model, &values);
            Ok(driven
                .iter()
                .map(|pad| {
                    t_cloud_wrist.transform_point(poses[pad.link].transform_point(pad.centre_link))
                })
                .collect())
        };
        // The smallest gap of the fingers this actuator drives, at actuator value q.
        let gap = |q: f64| -> Result<f64, HandError> {
            let mut best = f64::INFINITY;
            for (pad, c) in driven.iter().zip(centres(q)?) {
                if let Some(d) = object.distance_m(c) {
                    best = best.min(d - pad.radius_m);
                }
            }
            Ok(best)
        };
        // Whether any of them is within the tolerance at q; a pad is queried only when the
        // bound from its last query (its distance falls no faster than it moves) allows it.
        let mut known: Vec<Option<([f64; 3], f64)>> = vec![None; driven.len()];
        let mut touches = |q: f64| -> Result<bool, HandError> {
            for ((pad, c), known) in driven.iter().zip(centres(q)?).zip(&mut known) {
                if gap_bound(*known, c, pad.radius_m).is_some_and(|b| b > params.tolerance_m)
                    && object
                        .solid
                        .is_none_or(|s| s.signed_distance_m(c) - pad.radius_m > params.tolerance_m)
                {
                    continue;
                }
                let Some(d) = object.nearest(c).map(|(_, d)| d) else {
                    continue;
                };
                *known = Some((c, d));
                let solid = object
                    .solid
                    .map_or(f64::INFINITY, |s| s.signed_distance_m(c));
                if d.min(solid) - pad.radius_m <= params.tolerance_m {
                    return Ok(true);
                }
            }
            Ok(false)
        };
        let from = start[k].clamp(lo, hi);
        if gap(from)? <= params.tolerance_m {
            stop[k] = from;
            continue;
        }
        // March in steps of at most 1/200 of the range, then bisect to within the tolerance.
        let steps = 200;
        let mut a = from;
        let mut hit = None;
        for s in 1..=steps {
            let q = from + (hi - from) * s as f64 / steps as f64;
            if touches(q)? {
                hit = Some(q);
                break;
            }
            a = q;
        }
        let Some(mut b) = hit else {
            stop[k] = hi;
            continue;
        };
        for _ in 0..60 {
            let m = (a + b) / 2.0;
            let g = gap(m)?;
            if g <= params.tolerance_m {
                b = m;
                if g >= 0.0 {
                    break;
                }
            } else {
                a = m;
            }
        }
        stop[k] = b;
    }
    let samples = samples.max(2);
    let out = (0..samples)
        .map(|i| {
            let f = i as f64 / (samples - 1) as f64;
            let actuators = std::array::from_fn(|k| start[k] + (stop[k] - start[k]) * f);
            Sample {
                time_s: duration_s * f,
                actuators,
                joints: Vec::new(),
                measured: Default::default(),
                wrist: None,
            }
        })
        .collect();
    Ok(Recording {
        metadata: Metadata {
            units: ActuatorUnits::Rad,
            ..metadata
        },
        samples: out,
    })
}

impl TactileImage {
    /// An RGB picture, `scale` pixels per cell: grey by height (dark low, bright high), texture
    /// cells tinted blue, empty cells black.
    pub fn to_rgb(&self, scale: usize) -> (Vec<u8>, usize) {
        let (lo, hi) = self.height_range_m().unwrap_or((0.0, 0.0));
        let span = (hi - lo).max(1e-6);
        let side = self.cells * scale;
        let mut rgb = vec![0u8; side * side * 3];
        for y in 0..side {
            for x in 0..side {
                let at = (y / scale) * self.cells + x / scale;
                let h = self.height_m[at];
                if !h.is_finite() {
                    continue;
                }
                let g = 40.0 + 215.0 * (h - lo) / span;
                let px = if self.texture[at] {
                    [g * 0.35, g * 0.75, g.max(140.0)]
                } else {
                    [g, g, g]
                };
                // Image rows go from +v (top) to −v, so that the picture is seen from the finger.
                let o = ((side - 1 - y) * side + x) * 3;
                for c in 0..3 {
                    rgb[o + c] = px[c].round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        (rgb, side)
    }

    /// The lowest and highest height in the image, metres (`None` when it is empty): the
    /// range its grey ramp spans, dark to bright.
    pub fn height_range_m(&self) -> Option<(f64, f64)> {
        let finite = self.height_m.iter().copied().filter(|h| h.is_finite());
        let lo = finite.clone().fold(f64::INFINITY, f64::min);
        let hi = finite.fold(f64::NEG_INFINITY, f64::max);
        (lo <= hi).then_some((lo, hi))
    }

    /// The grey of height `h_m` in [`TactileImage::to_rgb`]'s ramp, 40 (lowest) to 255.
    pub fn grey_of(&self, h_m: f64) -> u8 {
        let (lo, hi) = self.height_range_m().unwrap_or((0.0, 0.0));
        let span = (hi - lo).max(1e-6);
        (40.0 + 215.0 * ((h_m - lo) / span).clamp(0.0, 1.0)).round() as u8
    }

    /// Encodes [`TactileImage::to_rgb`] as PNG.
    pub fn to_png(&self, scale: usize) -> Result<Vec<u8>, HandError> {
        let (rgb, side) = self.to_rgb(scale);
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, side as u32, side as u32);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder
                .write_header()
                .map_err(|e| HandError::Encode(e.to_string()))?;
            writer
                .write_image_data(&rgb)
                .map_err(|e| HandError::Encode(e.to_string()))?;
        }
        Ok(bytes)
    }
}

/// Measured against computed fingertip positions at a recording's last sample that carries
/// measurements (the grasp), wrist frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Localization {
    /// The recording's finger count.
    pub finger_count: u8,
    /// Per finger: (finger, error in metres).
    pub errors_m: Vec<(Finger, f64)>,
    /// Root mean square of the errors.
    pub rmse_m: f64,
}

/// Localization error of a recording with measured fingertips, or `None` without them.
pub fn localization(
    model: &RobotModel,
    recording: &Recording,
) -> Result<Option<Localization>, HandError> {
    let Some(sample) = recording
        .samples
        .iter()
        .rev()
        .find(|s| !s.measured.is_empty())
    else {
        return Ok(None);
    };
    let map = ActuatorMap::for_model(model)?;
    let values = map.joint_values(model, &sample.actuators, recording.metadata.units)?;
    let poses = forward(model, &values);
    let mut errors_m = Vec::new();
    for (&finger, measured) in &sample.measured {
        let Some(link) = map.fingertip(finger) else {
            continue;
        };
        let d = sub(poses[link].translation, *measured);
        errors_m.push((finger, dot(d, d).sqrt()));
    }
    let rmse_m =
        (errors_m.iter().map(|(_, e)| e * e).sum::<f64>() / errors_m.len().max(1) as f64).sqrt();
    Ok(Some(Localization {
        finger_count: recording.metadata.fingers,
        errors_m,
        rmse_m,
    }))
}

/// Localization errors of several recordings pooled under one key (a finger count, a
/// material): the paper's Tables 5 and 6.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LocalizationGroup<K> {
    /// The key shared by the group.
    pub key: K,
    /// Recordings in the group.
    pub recordings: usize,
    /// Fingertip measurements pooled.
    pub fingertips: usize,
    /// Mean fingertip error, metres.
    pub mean_m: f64,
    /// Root mean square fingertip error, metres.
    pub rmse_m: f64,
    /// Largest fingertip error, metres.
    pub max_m: f64,
    /// Mean error per finger (thumb first), metres; `None` where no recording measured it.
    pub per_finger_mean_m: [Option<f64>; 5],
}

/// Pools localization results by key, in key order. Results without measurements are not
/// passed in; a group's figures are over all its fingertip errors.
pub fn group_localization<K: Ord + Clone>(
    results: &[(K, Localization)],
) -> Vec<LocalizationGroup<K>> {
    let mut keys: Vec<K> = results.iter().map(|(k, _)| k.clone()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|key| {
            let members: Vec<&Localization> = results
                .iter()
                .filter(|(k, _)| *k == key)
                .map(|(_, l)| l)
                .collect();
            let errors: Vec<f64> = members
                .iter()
                .flat_map(|l| l.errors_m.iter().map(|(_, e)| *e))
                .collect();
            let n = errors.len().max(1) as f64;
            let per_finger_mean_m = std::array::from_fn(|f| {
                let e: Vec<f64> = members
                    .iter()
                    .flat_map(|l| l.errors_m.iter())
                    .filter(|(finger, _)| *finger == FINGERS[f])
                    .map(|(_, e)| *e)
                    .collect();
                (!e.is_empty()).then(|| e.iter().sum::<f64>() / e.len() as f64)
            });
            LocalizationGroup {
                key,
                recordings: members.len(),
                fingertips: errors.len(),
                mean_m: errors.iter().sum::<f64>() / n,
                rmse_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
                max_m: errors.iter().copied().fold(0.0, f64::max),
                per_finger_mean_m,
            }
        })
        .collect()
}

#[cfg(test)]
mod grouping_tests {
    use super::*;

    #[test]
    fn groups_pool_every_fingertip_of_their_recordings() {
        let l = |count: u8, errors: &[(Finger, f64)]| Localization {
            finger_count: count,
            errors_m: errors.to_vec(),
            rmse_m: 0.0,
        };
        let results = vec![
            (3u8, l(3, &[(Finger::Thumb, 0.001), (Finger::Index, 0.003)])),
            (2u8, l(2, &[(Finger::Thumb, 0.002)])),
            (
                3u8,
                l(3, &[(Finger::Thumb, 0.003), (Finger::Middle, 0.001)]),
            ),
        ];
        let groups = group_localization(&results);
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0].key, 2);
        assert_eq!(groups[1].recordings, 2);
        assert_eq!(groups[1].fingertips, 4);
        assert!((groups[1].mean_m - 0.002).abs() < 1e-15);
        let rmse = ((1.0 + 9.0 + 9.0 + 1.0) / 4.0f64).sqrt() * 1e-3;
        assert!((groups[1].rmse_m - rmse).abs() < 1e-15);
        assert_eq!(groups[1].max_m, 0.003);
        assert_eq!(groups[1].per_finger_mean_m[0], Some(0.002));
        assert_eq!(groups[1].per_finger_mean_m[2], Some(0.001));
        assert_eq!(groups[1].per_finger_mean_m[4], None);
    }
}
