//! The moment tree's unit tests: the sums against point-by-point sums, each kernel against
//! the others, the build's invariants.

use super::build::*;
use super::*;
use crate::texture::reference;

/// Every point's sums through the groups, in cloud order, and how many blocks went by
/// their band (of those, how many were as wide as the ball) and by their leaves.
fn all_sums(tree: &MomentTree, n: usize, r: f64, group: usize) -> (Vec<Sums>, [usize; 3]) {
    all_sums_by(tree, n, r, group, BandKernel::detect())
}

/// [`all_sums`] with the band summed by `kernel`.
fn all_sums_by(
    tree: &MomentTree,
    n: usize,
    r: f64,
    group: usize,
    kernel: BandKernel,
) -> (Vec<Sums>, [usize; 3]) {
    let mut out = vec![None; n];
    let mut scratch = Scratch {
        kernel,
        ..Scratch::default()
    };
    let mut covered = 0;
    for g in tree.groups(group) {
        assert!(g.len as usize <= group.max(tree_leaf_max(tree)));
        covered += g.len as usize;
        tree.group_sums(g, r, &mut scratch, |i, s| {
            assert!(out[i].is_none(), "point {i} visited twice");
            out[i] = Some(*s);
        });
    }
    assert_eq!(covered, n);
    let sums = out
        .into_iter()
        .map(|s| s.expect("every point visited"))
        .collect();
    let [by_band, by_leaves] = scratch.paths;
    (sums, [by_band, scratch.wide, by_leaves])
}

fn tree_leaf_max(tree: &MomentTree) -> usize {
    tree.nodes
        .iter()
        .filter(|n| n.left == LEAF)
        .map(|n| (n.end - n.start) as usize)
        .max()
        .unwrap_or(0)
}

#[test]
fn group_sums_equal_point_by_point_sums_and_memory_stays_in_budget() {
    // A wavy sheet with a grey pattern, a distant cluster, and duplicates.
    let mut points = Vec::new();
    let mut grey = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            let (x, z) = (i as f32 * 0.002, j as f32 * 0.002);
            points.push([x, 0.01 * (x * 40.0).sin(), z]);
            grey.push(f64::from((i * 7 + j * 3) % 11) / 10.0);
        }
    }
    for k in 0..50 {
        points.push([1.0 + 0.001 * k as f32, 0.5, -0.3]);
        grey.push(0.7);
    }
    points.extend([[0.05, 0.0, 0.05]; 300]);
    grey.extend([0.3; 300]);
    let index = crate::texture::Neighbourhoods::build(&points, 32).unwrap();
    for leaf in [8, 32, 256] {
        let tree = MomentTree::build(&points, &grey, leaf);
        // With the features' outputs, well inside the budget of 64 bytes per point.
        assert!(
            tree.heap_bytes() / points.len() <= 40,
            "{} B/point",
            tree.heap_bytes() / points.len()
        );
        for r in [1e-16, 0.003, 0.01, 0.05, 2.0] {
            for group in [1, 32, 100] {
                let (sums, [by_band, wide, by_leaves]) = all_sums(&tree, points.len(), r, group);
                // Every block by its band, some as wide as the ball on this 2 mm grid at
                // 3 mm (no sure points); all by their leaves only where float32 cannot
                // hold the bounds (r² below 10⁻³⁰).
                if r < 1e-15 {
                    assert_eq!(by_band, 0, "r {r}");
                    assert!(by_leaves > 0, "r {r}");
                } else {
                    assert_eq!(by_leaves, 0, "r {r}: {by_band} by the band");
                    assert!(by_band > 0, "r {r}");
                }
                if r == 0.003 && group > 1 {
                    assert!(
                        wide > 0,
                        "r {r}, group {group}: no block as wide as the ball"
                    );
                }
                for (k, s) in sums.iter().enumerate() {
                    let b = reference::neighbour_sums(&index, &points, &grey, k, r);
                    assert_eq!(s.n, b.count, "count at {k}, r {r}, leaf {leaf}");
                    let scale = r * r * f64::from(b.count);
                    let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-12 * s;
                    let n = f64::from(b.count);
                    for a in 0..3 {
                        assert!(close(s.d[a], b.d[a], r * n), "{s:?} {b:?}");
                    }
                    for a in 0..6 {
                        assert!(close(s.dd[a], b.dd[a], scale), "{s:?} {b:?}");
                    }
                    assert!(close(s.g, b.g, n), "{s:?} {b:?}");
                    assert!(close(s.gg, b.gg, n), "{s:?} {b:?}");
                }
            }
        }
    }
}

/// Uniform numbers in [−0.5, 0.5) from `seed`.
fn centred_random(seed: u64) -> impl FnMut() -> f64 {
    let mut next = crate::texture::xorshift(seed);
    move || (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx2_lanes_give_each_querys_fused_member_sums_bit_for_bit() {
    let Some(v3) = pulp::x86::V3::try_new() else {
        println!("skipped: this CPU has no AVX2 and FMA");
        return;
    };
    let mut random = centred_random(0x9e37_79b9_7f4a_7c15);
    let r = 0.25f64;
    let r2 = r * r;
    // Every number of queries a block can have passes of four for, so that each grey
    // pass (one to four passes' masks at a time) and the lanes past the queries are met.
    for queries in [1, 3, 4, 5, 8, 13, 16, 17, 24, 29, 32] {
        let mut lanes = Lanes::empty();
        for l in 0..queries {
            for a in 0..3 {
                // On a grid of 1/64, so that points at exact offsets below are exact.
                lanes.xyz[a][l] = (random() * 16.0).round() / 64.0;
            }
            lanes.grey[l] = random();
        }
        // Random points around the queries, about half of them in each ball, and points
        // exactly on a sphere (|d|² = r², which is in) or at a query (zero offsets).
        let mut band = Band::default();
        let len = 600;
        band.reserve(len, BandKernel::Lanes(pulp::Arch::V3(v3)));
        for i in 0..len {
            let l = i % queries;
            let p = match i % 7 {
                0 => [lanes.xyz[0][l] + r, lanes.xyz[1][l], lanes.xyz[2][l]],
                1 => [lanes.xyz[0][l], lanes.xyz[1][l], lanes.xyz[2][l] - r],
                2 => [lanes.xyz[0][l], lanes.xyz[1][l], lanes.xyz[2][l]],
                _ => [random() * 0.7, random() * 0.7, random() * 0.7],
            };
            for a in 0..3 {
                band.xyz[a][i] = p[a];
            }
            band.grey[i] = random();
        }
        let mut out = LaneSums::default();
        BandSums::run(v3, &mut band, len, &lanes, queries, r2, &mut out);
        let mut members = 0;
        for l in 0..queries {
            // The query's members in the band's order, by the one float64 test, every
            // product by `f64::mul_add`.
            let mut e = Sums::default();
            for i in 0..len {
                let o = [0, 1, 2].map(|a| band.xyz[a][i] - lanes.xyz[a][l]);
                if o[0] * o[0] + o[1] * o[1] + o[2] * o[2] > r2 {
                    continue;
                }
                let g = band.grey[i];
                e.n += 1;
                for a in 0..3 {
                    e.d[a] += o[a];
                }
                let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
                for (sum, (a, b)) in e.dd.iter_mut().zip(pairs) {
                    *sum = o[a].mul_add(o[b], *sum);
                }
                e.g += g;
                e.gg = g.mul_add(g, e.gg);
            }
            members += e.n;
            let lane = out.lane(l);
            let bits = |s: &Sums| {
                let mut v = vec![u64::from(s.n), s.g.to_bits(), s.gg.to_bits()];
                v.extend(s.d.iter().chain(&s.dd).map(|x| x.to_bits()));
                v
            };
            assert_eq!(bits(&lane), bits(&e), "{queries} queries, lane {l}");
        }
        let share = f64::from(members) / (len * queries) as f64;
        assert!(share > 0.3 && share < 0.7, "{share}");
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
#[cfg(target_arch = "x86_64")]
fn avx2_gather_finds_the_scalar_loops_sure_points_and_band() {
    let Some(v3) = pulp::x86::V3::try_new() else {
        println!("skipped: this CPU has no AVX2 and FMA");
        return;
    };
    // A cloud of 1,003 points (the last leaf ends short of eight at the tree's end, where
    // the gather pads), grey values at random.
    let mut random = centred_random(0xbb67_ae85_84ca_a73b);
    let points: Vec<[f32; 3]> = (0..1003)
        .map(|_| [random() as f32, random() as f32, 0.2 * random() as f32])
        .collect();
    let grey: Vec<f64> = (0..points.len()).map(|_| random() + 0.5).collect();
    let tree = MomentTree::build(&points, &grey, 16);
    let leaves: Vec<(u32, u32)> = tree
        .nodes
        .iter()
        .filter(|n| n.left == LEAF)
        .map(|n| (n.start, n.end))
        .collect();
    assert!(leaves.iter().any(|l| (l.1 - l.0) % 8 != 0), "no short leaf");
    assert!(leaves.iter().any(|l| l.1 as usize == points.len()));
    let kernel = BandKernel::Lanes(pulp::Arch::V3(v3));
    for (centre, inner, outer) in [
        ([0.0f32, 0.0, 0.0], 0.2, 0.3),
        ([0.31, -0.12, 0.05], 0.12, 0.4),
        ([-0.4, 0.4, 0.0], 0.0, 0.25),
        ([0.1, 0.1, 0.1], 0.5, 0.9),
    ] {
        let c64 = centre.map(f64::from);
        let gm = 0.45;
        let Some(bounds) = Prefilter::band(inner, outer) else {
            panic!("no bounds for {inner}, {outer}");
        };
        // Every leaf, the last included; and every other one.
        for ranges in [leaves.clone(), leaves.iter().copied().step_by(2).collect()] {
            let candidates: usize = ranges.iter().map(|r| (r.1 - r.0) as usize).sum();
            let mut band = Band::default();
            band.reserve(candidates + GATHER, kernel);
            let gather = Gather {
                simd: v3,
                tree: &tree,
                ranges: &ranges,
                centre: (c64, gm),
                bounds,
                band: &mut band,
            };
            let (sums, count) = pulp::Simd::vectorize(v3, gather);
            // The scalar loop of `block_sums`.
            let mut expected = Sums::default();
            let mut want = Band::default();
            want.reserve(candidates + GATHER, kernel);
            for a in 0..3 {
                want.xyz[a].resize(candidates + GATHER, 0.0);
            }
            let mut n = 0;
            for &(start, end) in &ranges {
                let (start, end) = (start as usize, end as usize);
                for from in (start..end).step_by(64) {
                    let to = (from + 64).min(end);
                    let xyz = [0, 1, 2].map(|a| &tree.xyz[a][from..to]);
                    let (sure, maybe) = sure_and_maybe(xyz, centre, bounds);
                    tree.add_bits(sure, from..to, c64, gm, &mut expected);
                    let out = (&mut want.xyz, &mut want.grey[..]);
                    let source = (&tree.xyz, &tree.grey[..]);
                    n += copy_points(source, maybe & !sure, from, out, n, (f64::from, gm));
                }
            }
            // Some points sure (none where the block is as wide as the ball), some in the band.
            assert!(n > 0, "{centre:?}: nothing in the band");
            assert_eq!(expected.n > 0, inner > 0.0, "{centre:?}: {expected:?}");
            assert_eq!(count, n, "{centre:?}");
            for a in 0..3 {
                assert_eq!(band.xyz[a][..n], want.xyz[a][..n], "{centre:?}");
            }
            assert_eq!(band.grey[..n], want.grey[..n], "{centre:?}");
            assert_eq!(sums.n, expected.n, "{centre:?}");
            let scale = outer * outer * f64::from(expected.n);
            let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-13 * s;
            for a in 0..3 {
                assert!(close(
                    sums.d[a],
                    expected.d[a],
                    outer * f64::from(expected.n)
                ));
            }
            for a in 0..6 {
                assert!(
                    close(sums.dd[a], expected.dd[a], scale),
                    "{sums:?} {expected:?}"
                );
            }
            let n_sure = f64::from(expected.n);
            assert!(close(sums.g, expected.g, n_sure), "{sums:?} {expected:?}");
            assert!(close(sums.gg, expected.gg, n_sure), "{sums:?} {expected:?}");
        }
    }
}

#[test]
fn avx512_passes_narrowed_to_their_queries_find_the_same_members() {
    let Some(v4) = pulp::x86::V4::try_new() else {
        println!("skipped: this CPU has no AVX-512");
        return;
    };
    let mut random = centred_random(0x6a09_e667_f3bc_c908);
    let r = 0.25f64;
    let r2 = r * r;
    // Clustered queries (each pass narrowed), spread ones (the whole band), one pass.
    for (queries, spread) in [
        (32, 0.1),
        (29, 0.1),
        (13, 0.1),
        (9, 0.1),
        (32, 0.7),
        (8, 0.1),
    ] {
        let mut lanes = Lanes::empty();
        for l in 0..queries {
            for a in 0..3 {
                // On a grid of 1/256, so that points at exact offsets below are exact.
                lanes.xyz[a][l] = (random() * spread * 256.0).round() / 256.0;
            }
            lanes.grey[l] = random();
        }
        // Points exactly on a query's sphere (in), a hair beyond it (out), at a query,
        // and at random around the queries, some sure to be in every ball and some in none.
        let mut band = Band::default();
        let len = 900;
        band.reserve(len + GATHER, BandKernel::Lanes(pulp::Arch::V4(v4)));
        for i in 0..len {
            let l = i % queries;
            let q = [0, 1, 2].map(|a| lanes.xyz[a][l]);
            let p = match i % 6 {
                0 => [q[0] + r, q[1], q[2]],
                1 => [q[0], q[1], q[2] - r],
                2 => [q[0], q[1] + r + f64::powi(2.0, -40), q[2]],
                3 => q,
                _ => [random() * 0.9, random() * 0.9, random() * 0.9],
            };
            for a in 0..3 {
                band.xyz[a][i] = p[a];
            }
            band.grey[i] = random();
        }
        let mut out = LaneSums::default();
        BandSums::run(v4, &mut band, len, &lanes, queries, r2, &mut out);
        for l in 0..queries {
            // The query's members by the one float64 test, their sums about the query.
            let mut e = Sums::default();
            for i in 0..len {
                let o = [0, 1, 2].map(|a| band.xyz[a][i] - lanes.xyz[a][l]);
                if o[0] * o[0] + o[1] * o[1] + o[2] * o[2] <= r2 {
                    e.add_point(o, band.grey[i]);
                }
            }
            let lane = out.lane(l);
            assert_eq!(lane.n, e.n, "{queries} queries, lane {l}");
            assert!(e.n >= 50, "{}", e.n);
            let n = f64::from(e.n);
            let close = |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-12 * scale;
            for a in 0..3 {
                assert!(close(lane.d[a], e.d[a], r * n), "{lane:?} {e:?}");
            }
            for a in 0..6 {
                assert!(close(lane.dd[a], e.dd[a], r2 * n), "{lane:?} {e:?}");
            }
            assert!(
                close(lane.g, e.g, n) && close(lane.gg, e.gg, n),
                "{lane:?} {e:?}"
            );
        }
    }
}

/// Every kernel this CPU can run, the per-query one first.
fn kernels() -> Vec<(&'static str, BandKernel)> {
    let mut k = vec![
        ("per query", BandKernel::PerQuery),
        ("lanes, scalar", BandKernel::Lanes(pulp::Arch::Scalar)),
    ];
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(v3) = pulp::x86::V3::try_new() {
            k.push(("lanes, AVX2", BandKernel::Lanes(pulp::Arch::V3(v3))));
        }
        if let Some(v4) = pulp::x86::V4::try_new() {
            k.push(("lanes, AVX-512", BandKernel::Lanes(pulp::Arch::V4(v4))));
        }
    }
    k
}

#[test]
fn every_band_kernel_gives_the_same_sums() {
    // A noisy wavy sheet (the band's points at every distance from the sphere), with
    // duplicates, so that blocks of every size occur.
    let mut points = Vec::new();
    let mut grey = Vec::new();
    let mut next = crate::texture::xorshift(0x2545_f491_4f6c_dd1d);
    let mut noise = || (next() >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
    for i in 0..70 {
        for j in 0..70 {
            let (x, z) = (i as f32 * 0.0021, j as f32 * 0.0019);
            points.push([
                x + 0.0004 * noise(),
                0.01 * (x * 40.0).sin() + 0.0005 * noise(),
                z,
            ]);
            grey.push(f64::from(noise() + 0.5));
        }
    }
    points.extend([[0.07, 0.0, 0.07]; 40]);
    grey.extend([0.25; 40]);
    let found = kernels();
    println!(
        "kernels: {:?}",
        found.iter().map(|k| k.0).collect::<Vec<_>>()
    );
    for leaf in [16, 32, 64] {
        let tree = MomentTree::build(&points, &grey, leaf);
        for r in [0.006, 0.02, 0.05] {
            let (per_query, [by_band, _, by_leaves]) =
                all_sums_by(&tree, points.len(), r, 64, found[0].1);
            assert!(
                by_band > 0 && by_leaves == 0,
                "r {r}: {by_band} / {by_leaves}"
            );
            let mut lanes_blocks = None;
            for &(name, kernel) in &found[1..] {
                let (sums, [lane_blocks, wide, _]) =
                    all_sums_by(&tree, points.len(), r, 64, kernel);
                // Blocks of up to 32 queries, so fewer blocks than the per-query 8; at
                // the smallest radius some as wide as the ball (their band without sure
                // points, against the per-query kernel's narrower blocks).
                assert!(
                    lane_blocks < by_band,
                    "{name}, r {r}: {lane_blocks} / {by_band}"
                );
                if r < 0.01 {
                    assert!(wide > 0, "{name}, r {r}: no block as wide as the ball");
                }
                // The same members; the sums to rounding (the blocks' shared sums are
                // taken over other blocks than the per-query kernel's).
                for (k, (a, b)) in per_query.iter().zip(&sums).enumerate() {
                    assert_eq!(a.n, b.n, "{name}, point {k}, r {r}, leaf {leaf}");
                    let n = f64::from(a.n);
                    let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-12 * s;
                    for i in 0..3 {
                        assert!(close(a.d[i], b.d[i], r * n), "{name}: {a:?} {b:?}");
                    }
                    for i in 0..6 {
                        assert!(close(a.dd[i], b.dd[i], r * r * n), "{name}: {a:?} {b:?}");
                    }
                    assert!(
                        close(a.g, b.g, n) && close(a.gg, b.gg, n),
                        "{name}: {a:?} {b:?}"
                    );
                }
                // Every lanes kernel, the same blocks (on AVX-512 the sure points are
                // summed eight at a time, so their sums differ in rounding only).
                assert_eq!(
                    *lanes_blocks.get_or_insert(lane_blocks),
                    lane_blocks,
                    "{name}, r {r}"
                );
            }
        }
    }
}

#[test]
fn blocks_whose_bounds_float32_cannot_hold_go_by_their_leaves() {
    // Points 2.5·10¹⁴ apart on a line (a cloud in absurd units): r² = 9·10²⁸ is within
    // float32's range, but every block's r + ρ is beyond 10¹⁵, so no block has a band;
    // each ball holds the point and its neighbours on either side.
    let points: Vec<[f32; 3]> = (0..16).map(|k| [k as f32 * 2.5e14, 0.0, 0.0]).collect();
    let grey: Vec<f64> = (0..16).map(|k| f64::from(k % 5) / 4.0).collect();
    let r = 3e14;
    let tree = MomentTree::build(&points, &grey, 16);
    for (name, kernel) in kernels() {
        let (sums, [by_band, _, by_leaves]) = all_sums_by(&tree, points.len(), r, 64, kernel);
        assert_eq!(by_band, 0, "{name}");
        assert!(by_leaves > 0, "{name}");
        for (k, s) in sums.iter().enumerate() {
            let neighbours: Vec<usize> = (k.saturating_sub(1)..(k + 2).min(16)).collect();
            assert_eq!(s.n as usize, neighbours.len(), "{name}, point {k}");
            let x = |j: usize| f64::from(points[j][0]);
            let d: f64 = neighbours.iter().map(|&j| x(j) - x(k)).sum();
            assert!((s.d[0] - d).abs() <= 1e-12 * r, "{name}, point {k}: {s:?}");
            let g: f64 = neighbours.iter().map(|&j| grey[j] - grey[k]).sum();
            assert!((s.g - g).abs() <= 1e-12, "{name}, point {k}: {s:?}");
        }
    }
}

#[test]
fn boxes_are_tight_and_the_nodes_are_allocated_once() {
    // Distinct points: the node count is exactly `node_count`'s, in one allocation; with
    // a heap of identical points (one leaf whatever its size) and a few outliers (which a
    // sample of the points can miss), at most that many.
    let distinct: Vec<[f32; 3]> = (0..(PARALLEL_BUILD + 4321))
        .map(|k| {
            let t = k as f32 * 0.61;
            [t.sin(), (t * 0.7).cos() * 0.3, (k % 89) as f32 * 0.002]
        })
        .collect();
    let mut heaped = vec![[0.25f32, 0.5, 0.75]; 3000];
    heaped.extend([[0.3f32, 0.5, 0.75], [0.25, 0.1, 0.75], [0.25, 0.5, 0.0]]);
    for (points, exact) in [(distinct, true), (heaped, false)] {
        let grey: Vec<f64> = (0..points.len()).map(|k| (k % 7) as f64 / 6.0).collect();
        for leaf in [16, 32, 256] {
            let tree = MomentTree::build(&points, &grey, leaf);
            let count = node_count(points.len(), leaf);
            if exact {
                assert_eq!(tree.nodes.len(), count, "leaf {leaf}");
            } else {
                assert!(tree.nodes.len() < count, "leaf {leaf}");
            }
            assert_eq!(tree.nodes.capacity(), count, "leaf {leaf}: grown after all");
            for node in &tree.nodes {
                let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                for i in node.start as usize..node.end as usize {
                    for a in 0..3 {
                        lo[a] = lo[a].min(tree.xyz[a][i]);
                        hi[a] = hi[a].max(tree.xyz[a][i]);
                    }
                }
                assert_eq!((node.lo, node.hi), (lo, hi), "leaf {leaf}");
            }
            // The outliers are split off: no leaf holds more than its size but the heap's.
            let big = tree.nodes.iter().filter(|n| n.left == LEAF);
            let big = big.filter(|n| (n.end - n.start) as usize > leaf);
            for n in big {
                let first = [0, 1, 2].map(|a| tree.xyz[a][n.start as usize]);
                for i in n.start as usize..n.end as usize {
                    assert_eq!([0, 1, 2].map(|a| tree.xyz[a][i]), first);
                }
            }
        }
    }
}

#[test]
fn nodes_and_blocks_come_in_whole_eights() {
    // A cloud of 8k points (k not a power of two): every node, every leaf's inner block
    // and every block of every group is a multiple of eight points, so the lanes' passes
    // are full; with 8k + 5 points, all but the nodes on one path.
    assert_eq!(
        (cut(40), cut(48), cut(56), cut(15), cut(9)),
        (16, 24, 24, 7, 4)
    );
    for extra in [0usize, 5] {
        let len = 8 * 1237 + extra;
        let points: Vec<[f32; 3]> = (0..len)
            .map(|k| {
                let t = k as f32 * 0.37;
                [t.sin(), (t * 1.3).cos(), (k % 101) as f32 * 0.003]
            })
            .collect();
        let grey = vec![0.5; len];
        for leaf in [16, 32, 48] {
            let tree = MomentTree::build(&points, &grey, leaf);
            let odd = tree.nodes.iter().filter(|n| (n.end - n.start) % 8 != 0);
            let depth = (len as f64).log2().ceil() as usize;
            assert!(
                odd.count() <= if extra == 0 { 0 } else { depth },
                "leaf {leaf}, {len} points"
            );
            for group in tree.groups(64) {
                let g = &tree.nodes[group.node as usize];
                let mut blocks = Vec::new();
                split_blocks(g.start, g.end, LANES as u32, &mut blocks);
                let mut inner = Vec::new();
                split_blocks(g.start, g.end, BLOCK, &mut inner);
                if (g.end - g.start).is_multiple_of(8) {
                    assert!(blocks.iter().all(|&(a, b)| (b - a) % 8 == 0), "{blocks:?}");
                    assert!(inner.iter().all(|&(a, b)| b - a == BLOCK), "{inner:?}");
                }
            }
        }
    }
}

proptest::proptest! {
    #[test]
    fn rank_sort_is_a_stable_sort_by_total_order(
        values in proptest::collection::vec(
            proptest::prop_oneof![
                (-1.0f32..1.0),
                proptest::strategy::Just(0.0f32),
                proptest::strategy::Just(-0.0f32),
                proptest::strategy::Just(0.25f32),
                proptest::strategy::Just(-7.5f32),
                proptest::strategy::Just(f32::MIN_POSITIVE),
            ],
            0..=RANK_SORT,
        ),
        axis in 0usize..3,
    ) {
        // Ties (and −0 against +0) included: the order is a stable sort's by `total_cmp`.
        let mut items: Vec<Item> = values
            .iter()
            .zip(0u32..)
            .map(|(&v, i)| {
                let mut p = [i as f32; 3];
                p[axis] = v;
                Item { p, i }
            })
            .collect();
        let mut expected = items.clone();
        expected.sort_by(|a, b| a.p[axis].total_cmp(&b.p[axis]));
        rank_sort(&mut items, axis);
        let order = |v: &[Item]| v.iter().map(|it| it.i).collect::<Vec<_>>();
        proptest::prop_assert_eq!(order(&items), order(&expected));
    }
}

#[test]
fn a_parallel_build_gives_the_same_tree_as_a_serial_one() {
    // Big enough for the parallel branch: compare with a tree built under one thread.
    let n = 3 * PARALLEL_BUILD;
    let points: Vec<[f32; 3]> = (0..n)
        .map(|k| {
            let t = k as f32 * 0.37;
            [t.sin(), (t * 1.3).cos(), (k % 97) as f32 * 0.01]
        })
        .collect();
    let grey: Vec<f64> = (0..n).map(|k| (k % 13) as f64 / 12.0).collect();
    let parallel = MomentTree::build(&points, &grey, 32);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let serial = pool.install(|| MomentTree::build(&points, &grey, 32));
    assert_eq!(parallel.order, serial.order);
    assert_eq!(parallel.nodes.len(), serial.nodes.len());
    for (a, b) in parallel.nodes.iter().zip(&serial.nodes) {
        assert_eq!(
            (a.start, a.end, a.left, a.right),
            (b.start, b.end, b.left, b.right)
        );
        assert_eq!(a.moments.n, b.moments.n);
    }
    // Every child range lies within its parent's, and the root covers everything.
    let root = &parallel.nodes[0];
    assert_eq!((root.start, root.end), (0, n as u32));
    for node in &parallel.nodes {
        if node.left != LEAF {
            let (l, r) = (
                &parallel.nodes[node.left as usize],
                &parallel.nodes[node.right as usize],
            );
            assert_eq!((l.start, l.end, r.end), (node.start, r.start, node.end));
        }
    }
}
