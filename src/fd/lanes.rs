//! The 9-point row of [`super::tensor_row`] (the pulled-back conductivity of the
//! coupled run) written with explicit AVX-512 lane shifts. Each block of a row (8 values
//! in `f64`, 16 in `f32`) is loaded once, and its west and east neighbours are the block
//! shifted by one lane (`valignq` / `valignd` with the blocks either side), so a node
//! costs eight loads (the three potential rows, five weight rows) instead of the
//! seventeen of the autovectorised loop, whose loads are unaligned, mostly split across
//! cache lines, and bound it.
//!
//! The arithmetic is that of the generic stencil (`sum_e w_e (v_e - c)`, edges E, W, N,
//! S, NE, SW, NW, SE, accumulated in that order) on the same operands, the multiply–adds
//! fused and `fma(-w, d, acc)` as `fnmadd(w, d, acc)` (one rounding of the same exact
//! value), so the bits are those of the generic row on every input (tested).
//!
//! Measured on AMD EPYC Zen 5 (family 26, model 2): the tensor row's share of a coupled
//! run falls by 20–30 % against the ionic kernel's (`docs/electrics.md` §10). The same
//! shifts on the 5-point row of the rigid tissue gained nothing there (that row waits
//! on the potential streamed from L2, not on its loads), so it stays autovectorised.
//! One of the crate's two `unsafe` uses (the other is the allocator
//! `host::CacheLineAligned`) is the call of the `#[target_feature(enable =
//! "avx512f")]` functions below, after `is_x86_feature_detected!("avx512f")` has said
//! that the CPU executes them.

use super::Rows;
use crate::real::Real;
#[cfg(target_arch = "x86_64")]
use crate::real::{RealSliceMut, RealSlices};

/// Whether this CPU runs the rows of this module (AVX-512F).
fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx512f");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Values per vector of `T` (64 bytes).
fn lanes<T>() -> usize {
    64 / std::mem::size_of::<T>()
}

/// The 9-point row of [`super::tensor_row`] into `out` (length `nx`) with lane shifts,
/// if this CPU has AVX-512F and the row holds at least one whole vector; returns
/// whether it did (if not, `out` is untouched and the caller runs the generic row).
///
/// # Panics
/// If a row of `rows` has fewer than `out.len()` values.
pub(super) fn tensor_row<T: Real>(rows: &Rows<'_, T>, out: &mut [T]) -> bool {
    let n = out.len();
    if !available() || n < lanes::<T>() {
        return false;
    }
    let r = rows;
    let rows = T::slices(
        [
            r.here,
            r.above,
            r.below,
            r.x_face,
            r.corner,
            r.corner_below,
            r.y_face,
            r.y_face_below,
        ]
        .map(|x| &x[..n]),
    );
    #[cfg(target_arch = "x86_64")]
    match (rows, T::slice_mut(out)) {
        (RealSlices::F64(rows), RealSliceMut::F64(out)) => {
            // SAFETY: the CPU has AVX-512F (`available`), the only target feature
            // the function is compiled for.
            unsafe { x86::f64s::tensor(rows, out) };
            return true;
        }
        (RealSlices::F32(rows), RealSliceMut::F32(out)) => {
            // SAFETY: as above.
            unsafe { x86::f32s::tensor(rows, out) };
            return true;
        }
        _ => {} // one `T`: not reached
    }
    let _ = rows; // no AVX-512 row on this target
    false
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    /// The rows in one precision: `$t` values in `$v` vectors of `$lanes` lanes, and the
    /// intrinsics of that precision.
    macro_rules! precision {
        ($name:ident, $t:ty, $v:ty, $lanes:literal, $set1:ident, $sub:ident,
         $mul:ident, $fmadd:ident, $fnmadd:ident, $to_int:ident, $from_int:ident,
         $alignr:ident) => {
            pub(super) mod $name {
                use std::arch::x86_64::*;

                const L: usize = $lanes;

                /// One block of `S` shifted rows (each one's west neighbours, values and
                /// east neighbours) and of `C` rows read as they are.
                struct Block<const S: usize, const C: usize> {
                    west: [$v; S],
                    centre: [$v; S],
                    east: [$v; S],
                    rows: [$v; C],
                }

                #[inline(always)]
                fn load(a: &[$t; L]) -> $v {
                    bytemuck::cast(*a)
                }

                /// `node` on every block of the rows into `out` (`n = out.len() >= L`
                /// values, every row at least as long), periodic along the row: the
                /// `n / L` whole blocks, then, if `L` does not divide `n`, the last `L`
                /// values as one more block (recomputing some of the nodes before it,
                /// to the same bits).
                #[target_feature(enable = "avx512f")]
                fn blocks<const S: usize, const C: usize>(
                    shifted: [&[$t]; S],
                    read: [&[$t]; C],
                    out: &mut [$t],
                    node: impl Fn(&Block<S, C>) -> $v,
                ) {
                    let n = out.len();
                    // (loops, not `array::map`: `map` is compiled without AVX-512, so a
                    // closure defined here, which has it, is not inlined into `map`)
                    let west = |prev: $v, cur: $v| {
                        $from_int($alignr::<{ L as i32 - 1 }>($to_int(cur), $to_int(prev)))
                    };
                    let east =
                        |cur: $v, next: $v| $from_int($alignr::<1>($to_int(next), $to_int(cur)));
                    let (mut whole, mut read_whole) = ([&[][..]; S], [&[][..]; C]);
                    for r in 0..S {
                        whole[r] = shifted[r][..n].as_chunks::<L>().0;
                    }
                    for c in 0..C {
                        read_whole[c] = read[c][..n].as_chunks::<L>().0;
                    }
                    let zero = $set1(0.0);
                    let mut block = Block {
                        west: [zero; S],
                        centre: [zero; S],
                        east: [zero; S],
                        rows: [zero; C],
                    };
                    let (mut prev, mut next) = ([zero; S], [zero; S]);
                    for r in 0..S {
                        prev[r] = $set1(shifted[r][n - 1]);
                        block.centre[r] = load(&whole[r][0]);
                    }
                    let (blocks_out, tail) = out.as_chunks_mut::<L>();
                    let has_tail = !tail.is_empty();
                    let whole_blocks = blocks_out.len();
                    let mut step = |q: usize, next: &[$v; S], o: &mut [$t; L]| {
                        for r in 0..S {
                            block.west[r] = west(prev[r], block.centre[r]);
                            block.east[r] = east(block.centre[r], next[r]);
                        }
                        for c in 0..C {
                            block.rows[c] = load(&read_whole[c][q]);
                        }
                        *o = bytemuck::cast(node(&block));
                        prev = block.centre;
                        block.centre = *next;
                    };
                    let (inner, last) = blocks_out.split_at_mut(whole_blocks - 1);
                    for (q, o) in inner.iter_mut().enumerate() {
                        for r in 0..S {
                            next[r] = load(&whole[r][q + 1]);
                        }
                        step(q, &next, o);
                    }
                    // after the whole blocks: the tail's first value, or the row's first
                    for r in 0..S {
                        next[r] = $set1(shifted[r][whole_blocks * L % n]);
                    }
                    step(whole_blocks - 1, &next, &mut last[0]);
                    if has_tail {
                        let last = |r: &[$t]| load(r[..n].last_chunk::<L>().expect("n >= L"));
                        for r in 0..S {
                            let centre = last(shifted[r]);
                            block.west[r] = west($set1(shifted[r][n - L - 1]), centre);
                            block.east[r] = east(centre, $set1(shifted[r][0]));
                            block.centre[r] = centre;
                        }
                        for c in 0..C {
                            block.rows[c] = last(read[c]);
                        }
                        *out.last_chunk_mut::<L>().expect("n >= L") = bytemuck::cast(node(&block));
                    }
                }

                /// The generic tensor stencil (`sum_e w_e (v_e - c)`, edges E, W, N, S,
                /// NE, SW, NW, SE) on `[here, above, below, x_face, corner,
                /// corner_below, y_face, y_face_below]`.
                #[target_feature(enable = "avx512f")]
                pub(in super::super) fn tensor(rows: [&[$t]; 8], out: &mut [$t]) {
                    let [here, above, below, x_face, corner, corner_below, y_face, y_face_below] =
                        rows;
                    let shifted = [here, above, below, x_face, corner, corner_below];
                    blocks(shifted, [y_face, y_face_below], out, |b: &Block<6, 2>| {
                        let (w, c, e) = (&b.west, &b.centre, &b.east);
                        let d = |v: $v| $sub(v, c[0]);
                        let acc = $mul(c[3], d(e[0])); // E: x_face
                        let acc = $fmadd(w[3], d(w[0]), acc); // W: x_face west
                        let acc = $fmadd(b.rows[0], d(c[1]), acc); // N: y_face
                        let acc = $fmadd(b.rows[1], d(c[2]), acc); // S: y_face below
                        let acc = $fmadd(c[4], d(e[1]), acc); // NE: corner
                        let acc = $fmadd(w[5], d(w[2]), acc); // SW: corner below, west
                        let acc = $fnmadd(w[4], d(w[1]), acc); // NW: -corner west
                        $fnmadd(c[5], d(e[2]), acc) // SE: -corner below
                    });
                }
            }
        };
    }

    precision!(
        f64s,
        f64,
        __m512d,
        8,
        _mm512_set1_pd,
        _mm512_sub_pd,
        _mm512_mul_pd,
        _mm512_fmadd_pd,
        _mm512_fnmadd_pd,
        _mm512_castpd_si512,
        _mm512_castsi512_pd,
        _mm512_alignr_epi64
    );
    precision!(
        f32s,
        f32,
        __m512,
        16,
        _mm512_set1_ps,
        _mm512_sub_ps,
        _mm512_mul_ps,
        _mm512_fmadd_ps,
        _mm512_fnmadd_ps,
        _mm512_castps_si512,
        _mm512_castsi512_ps,
        _mm512_alignr_epi32
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of `n` values of `T` that varies at every node.
    fn field<T: Real>(n: usize, seed: usize) -> Vec<T> {
        (0..n)
            .map(|i| T::narrow((((i + seed) * 7919) % 1009) as f64 / 1009.0 - 0.3))
            .collect()
    }

    /// The tensor row against [`Rows::node`] node by node, on rows of every length from
    /// one vector to three and a tail of every size (weights of both signs, so that the
    /// negated corner terms are exercised).
    fn tensor_same_bits_as_the_node_formula<T: Real>(lanes: usize) {
        for n in 1..3 * lanes + 2 {
            let f: Vec<Vec<T>> = (1..=8).map(|seed| field::<T>(n, seed)).collect();
            let rows = Rows {
                here: &f[0],
                above: &f[1],
                below: &f[2],
                x_face: &f[3],
                corner: &f[4],
                corner_below: &f[5],
                y_face: &f[6],
                y_face_below: &f[7],
            };
            let mut out = vec![T::nan(); n];
            let done = tensor_row(&rows, &mut out);
            assert_eq!(done, available() && n >= lanes, "n = {n}");
            if !done {
                assert!(out.iter().all(|x| x.is_nan()), "untouched when not done");
                continue;
            }
            for (i, &x) in out.iter().enumerate() {
                let expected = rows.node((i + n - 1) % n, i, (i + 1) % n);
                let bits = |x: T| x.widen().to_bits();
                assert_eq!(bits(x), bits(expected), "n = {n}, i = {i}");
            }
        }
    }

    #[test]
    fn f64_tensor_rows_have_the_bits_of_the_node_formula() {
        tensor_same_bits_as_the_node_formula::<f64>(8);
    }

    #[test]
    fn f32_tensor_rows_have_the_bits_of_the_node_formula() {
        tensor_same_bits_as_the_node_formula::<f32>(16);
    }
}
