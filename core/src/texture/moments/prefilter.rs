//! Float32 shortcuts to the float64 membership test, with margins that cover their rounding.

/// float32 bounds that settle most points of the float64 test `d² ≤ r²` four at a time.
///
/// In float32, `d² = dx² + dy² + dz²` from f32 differences is within a relative 2⁻²¹ of the
/// exact value (six roundings of 2⁻²⁴, all terms positive; underflow adds at most 1e-44,
/// nothing against `r² ≥ 1e-30`), and the float64 test's own rounding is 2⁻⁵¹. So a float32
/// value at most `r²(1 − 2⁻²⁰)` passes the float64 test for sure, one above `r²(1 + 2⁻²⁰)`
/// fails it for sure, and only the rare point between is tested in float64.
#[derive(Debug, Clone, Copy)]
pub(super) struct Prefilter {
    pub(super) sure_in: f32,
    pub(super) sure_out: f32,
}

impl Prefilter {
    /// None outside float32's comfortable range (the float64 test then does everything).
    pub(super) fn new(r2: f64) -> Option<Prefilter> {
        Prefilter::bounds(r2, r2, 2f64.powi(-20))
    }

    /// float32 bounds for distances to a block's centre: below `sure_in`, a point is within
    /// `inner` of it (exactly, and by a relative 2⁻²² at least); above `sure_out`, beyond
    /// `outer` (likewise). Margins of 2⁻¹⁹ over the 2⁻²¹ of float32 distances (see the type's
    /// doc) leave room for the rounding of `inner` and `outer` themselves.
    /// An `inner` below 10⁻¹⁵ (a block as wide as the ball or wider) leaves nothing sure to
    /// be within it (`sure_in` −1: no squared distance is below).
    pub(super) fn band(inner: f64, outer: f64) -> Option<Prefilter> {
        if inner < 1e-15 {
            let outer = Prefilter::bounds(outer * outer, outer * outer, 2f64.powi(-19))?;
            return Some(Prefilter {
                sure_in: -1.0,
                ..outer
            });
        }
        Prefilter::bounds(inner * inner, outer * outer, 2f64.powi(-19))
    }

    /// `inner2 (1 − margin)` rounded down and `outer2 (1 + margin)` rounded up to float32.
    pub(super) fn bounds(inner2: f64, outer2: f64, margin: f64) -> Option<Prefilter> {
        let range = 1e-30..=1e30;
        if !range.contains(&inner2) || !range.contains(&outer2) {
            return None;
        }
        let below = inner2 * (1.0 - margin);
        let above = outer2 * (1.0 + margin);
        let mut sure_in = below as f32;
        if f64::from(sure_in) > below {
            sure_in = sure_in.next_down();
        }
        let mut sure_out = above as f32;
        if f64::from(sure_out) < above {
            sure_out = sure_out.next_up();
        }
        Some(Prefilter { sure_in, sure_out })
    }
}

/// Membership bits (`|p − q|² ≤ r²` in float64) of at most 64 points.
#[inline(always)]
pub(super) fn membership(xyz: [&[f32]; 3], q64: [f64; 3], r2: f64) -> u64 {
    let mut mask = 0u64;
    for (bit, ((&x, &y), &z)) in xyz[0].iter().zip(xyz[1]).zip(xyz[2]).enumerate() {
        let d0 = f64::from(x) - q64[0];
        let d1 = f64::from(y) - q64[1];
        let d2 = f64::from(z) - q64[2];
        mask |= u64::from(d0 * d0 + d1 * d1 + d2 * d2 <= r2) << bit;
    }
    mask
}

/// The same bits as [`membership`], settled in float32 where that is certain.
#[inline(always)]
pub(super) fn membership_prefiltered(
    xyz: [&[f32]; 3],
    q32: [f32; 3],
    q64: [f64; 3],
    r2: f64,
    pre: Prefilter,
) -> u64 {
    let (mut mask, maybe) = sure_and_maybe(xyz, q32, pre);
    let mut unsure = maybe & !mask;
    while unsure != 0 {
        let j = unsure.trailing_zeros() as usize;
        unsure &= unsure - 1;
        let d0 = f64::from(xyz[0][j]) - q64[0];
        let d1 = f64::from(xyz[1][j]) - q64[1];
        let d2 = f64::from(xyz[2][j]) - q64[2];
        mask |= u64::from(d0 * d0 + d1 * d1 + d2 * d2 <= r2) << j;
    }
    mask
}

/// Bits of the (at most 64) points whose float32 squared distance to `q32` is at most
/// `sure_in`, and of those at most `sure_out`, four at a time.
#[inline(always)]
pub(super) fn sure_and_maybe(xyz: [&[f32]; 3], q32: [f32; 3], pre: Prefilter) -> (u64, u64) {
    let mut sure = [0u8; 64];
    let mut maybe = [0u8; 64];
    for ((((&x, &y), &z), s), m) in xyz[0]
        .iter()
        .zip(xyz[1])
        .zip(xyz[2])
        .zip(&mut sure)
        .zip(&mut maybe)
    {
        let (dx, dy, dz) = (x - q32[0], y - q32[1], z - q32[2]);
        let d2 = dx * dx + dy * dy + dz * dz;
        *s = u8::from(d2 <= pre.sure_in);
        *m = u8::from(d2 <= pre.sure_out);
    }
    let chunks = xyz[0].len().div_ceil(8);
    (pack_bits(&sure, chunks), pack_bits(&maybe, chunks))
}

/// The first `chunks` eight bytes of 0 or 1 as the bits of a word (byte j → bit j), eight at
/// a time.
#[inline(always)]
fn pack_bits(bytes: &[u8; 64], chunks: usize) -> u64 {
    let mut mask = 0u64;
    for (k, chunk) in bytes.chunks_exact(8).take(chunks).enumerate() {
        let mut word = [0u8; 8];
        word.copy_from_slice(chunk);
        // Multiplying gathers bit 0 of each byte into the top byte, byte j at bit 56 + j.
        let gathered = u64::from_le_bytes(word).wrapping_mul(0x0102_0408_1020_4080) >> 56;
        mask |= gathered << (8 * k);
    }
    mask
}
