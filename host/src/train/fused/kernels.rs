//! The fused learner's arithmetic: row-major matrix products on the `gemm`
//! crate (the kernels burn's flex backend itself multiplies with, here
//! called without a framework around them), and a tanh that vectorises.

use gemm::Parallelism;

/// A row-major matrix view: `rows x cols` elements of `data`, possibly read
/// transposed ([`Mat::t`]).
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    /// Element (i, j) is at `i * row_stride + j * col_stride`.
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Mat<'a> {
    /// The `rows x cols` row-major matrix in `data`.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(
            data.len() >= rows * cols,
            "internal: a {rows}x{cols} matrix over {} elements",
            data.len()
        );
        Mat {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Mat {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }
}

/// `out = a b` (`accumulate`: `out += a b`), `out` row-major `a.rows x b.cols`.
pub fn matmul(out: &mut [f32], a: Mat, b: Mat, accumulate: bool) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "internal: inner dimensions {k} and {}", b.rows);
    assert!(out.len() >= m * n, "internal: output too small");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            out[..m * n].fill(0.0);
        }
        return;
    }
    // The largest element offset each view reads, so the asserts below
    // bound every access of the kernel.
    let last = |x: &Mat| (x.rows - 1) * x.row_stride + (x.cols - 1) * x.col_stride;
    assert!(last(&a) < a.data.len() && last(&b) < b.data.len());
    // SAFETY: gemm reads `a` and `b` at offsets i * rs + j * cs for i < rows,
    // j < cols, which the asserts above keep inside their slices; it writes
    // `out` at i * n + j for i < m, j < n, inside `out` (asserted). The three
    // slices are distinct borrows (one mutable), so nothing aliases. Strides
    // fit in isize because they index slices.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            // One thread: the result is the same run to run.
            Parallelism::None,
        );
    }
}

/// Every row of `out` (rows of `bias.len()` elements) set to `bias`.
pub fn fill_rows(out: &mut [f32], bias: &[f32]) {
    for row in out.chunks_exact_mut(bias.len()) {
        row.copy_from_slice(bias);
    }
}

/// Adds the column sums of `x` (rows of `out.len()` elements) to `out`.
pub fn add_column_sums(out: &mut [f32], x: &[f32]) {
    for row in x.chunks_exact(out.len()) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

/// Runs `f` compiled for AVX2 where the CPU has it. The element-wise loops
/// below are plain multiplies and adds (Rust never fuses them into FMAs), so
/// both versions compute the same bits; the AVX2 one does 8 lanes at a time
/// instead of SSE2's 4.
#[inline(always)]
fn vectorised<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked on the line above), the
            // only requirement of calling a `target_feature(enable = "avx2")`
            // function.
            return unsafe { with_avx2(f) };
        }
    }
    f()
}

/// tanh of every element, in place: the rational approximation of Eigen's
/// and ONNX Runtime's vectorised tanh (a degree 13/6 odd/even pair on
/// [-9, 9]), whose error against the exact tanh stays below 1e-6 (tested).
/// libm's scalar `tanhf` does not vectorise, and at the paper's sizes it
/// would cost more than the matrix products.
pub fn tanh_in_place(x: &mut [f32]) {
    vectorised(|| x.iter_mut().for_each(|v| *v = tanh_approx(*v)));
}

#[inline(always)]
fn tanh_approx(v: f32) -> f32 {
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    // Plain multiply-adds, not `mul_add`: without FMA in the compile-time
    // target features `mul_add` is a call into libm per element.
    let z = v.clamp(-9.0, 9.0);
    let z2 = z * z;
    let p = z2 * A13 + A11;
    let p = z2 * p + A9;
    let p = z2 * p + A7;
    let p = z2 * p + A5;
    let p = z2 * p + A3;
    let p = z2 * p + A1;
    let q = z2 * B6 + B4;
    let q = z2 * q + B2;
    let q = z2 * q + B0;
    (z * p / q).clamp(-1.0, 1.0)
}

/// `d *= 1 - h^2` element by element: a gradient through tanh, from its output.
pub fn through_tanh(d: &mut [f32], h: &[f32]) {
    vectorised(|| {
        for (d, h) in d.iter_mut().zip(h) {
            *d *= 1.0 - h * h;
        }
    });
}

/// The sum of squares of `x`, in f64, over 8 interleaved partial sums (a
/// fixed order, so the same bits every run, that vectorises; one running
/// sum is a chain of dependent adds).
pub fn sum_of_squares(x: &[f32]) -> f64 {
    vectorised(|| {
        let mut acc = [0.0f64; 8];
        let chunks = x.chunks_exact(8);
        let tail = chunks.remainder();
        for c in chunks {
            for (a, &v) in acc.iter_mut().zip(c) {
                *a += f64::from(v) * f64::from(v);
            }
        }
        let tail: f64 = tail.iter().map(|&v| f64::from(v) * f64::from(v)).sum();
        acc.iter().sum::<f64>() + tail
    })
}

/// `x *= factor`, element by element.
pub fn scale(x: &mut [f32], factor: f32) {
    vectorised(|| x.iter_mut().for_each(|v| *v *= factor));
}

/// One Adam step over flat arrays, burn's operations in burn's order:
/// `m = b1 m + (1 - b1) g`, `v = b2 v + (1 - b2) g^2`,
/// `p -= lr (m c) / (sqrt v + e)` with the bias corrections folded into
/// `c` and `e` by the caller.
pub fn adam_step(
    params: &mut [f32],
    grads: &[f32],
    (moment_1, moment_2): (&mut [f32], &mut [f32]),
    (b1, b2): (f32, f32),
    (combined, eps, lr): (f32, f32, f32),
) {
    let (f1, f2) = (1.0 - b1, 1.0 - b2);
    vectorised(|| {
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(moment_1.iter_mut())
            .zip(moment_2.iter_mut())
        {
            *m = *m * b1 + g * f1;
            *v = *v * b2 + (g * g) * f2;
            let delta = (*m * combined) / (v.sqrt() + eps);
            *p -= delta * lr;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_is_within_1e_6_of_the_exact_one() {
        let xs: Vec<f32> = (-200_000..=200_000).map(|i| i as f32 * 1e-4).collect();
        let mut ys = xs.clone();
        tanh_in_place(&mut ys);
        let worst = xs
            .iter()
            .zip(&ys)
            .map(|(&x, &y)| (f64::from(x).tanh() - f64::from(y)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "worst error {worst}");
        let mut big = vec![30.0f32, -30.0, 0.0];
        tanh_in_place(&mut big);
        assert_eq!(big, vec![1.0, -1.0, 0.0]);
    }

    /// The AVX2 build of the element-wise loops computes the portable bits.
    #[test]
    fn vectorised_loops_compute_the_portable_bits() {
        let xs: Vec<f32> = (-5000..5000).map(|i| i as f32 * 1.37e-3).collect();
        let mut fast = xs.clone();
        tanh_in_place(&mut fast);
        let portable: Vec<f32> = xs.iter().map(|&x| tanh_approx(x)).collect();
        assert_eq!(fast, portable);
        let want: f64 = xs.iter().map(|&v| f64::from(v) * f64::from(v)).sum();
        assert!((sum_of_squares(&xs) - want).abs() < 1e-9 * want);
    }

    /// The three products the learner uses against a plain triple loop.
    #[test]
    fn products_match_the_definition() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let at = |i: usize, j: usize| a[i * k + j];
        let bt = |i: usize, j: usize| b[i * n + j];
        let mut c = vec![1.0; m * n];
        matmul(&mut c, Mat::new(&a, m, k), Mat::new(&b, k, n), true);
        for i in 0..m {
            for j in 0..n {
                let want: f32 = 1.0 + (0..k).map(|l| at(i, l) * bt(l, j)).sum::<f32>();
                assert!((c[i * n + j] - want).abs() < 1e-5);
            }
        }
        // a^T a: k x k.
        let mut g = vec![0.0; k * k];
        matmul(&mut g, Mat::new(&a, m, k).t(), Mat::new(&a, m, k), false);
        for i in 0..k {
            for j in 0..k {
                let want: f32 = (0..m).map(|l| at(l, i) * at(l, j)).sum();
                assert!((g[i * k + j] - want).abs() < 1e-5);
            }
        }
        // c b^T: m x k.
        let mut h = vec![0.0; m * k];
        matmul(&mut h, Mat::new(&c, m, n), Mat::new(&b, k, n).t(), false);
        for i in 0..m {
            for j in 0..k {
                let want: f32 = (0..n).map(|l| c[i * n + l] * bt(j, l)).sum();
                assert!((h[i * k + j] - want).abs() < 1e-5);
            }
        }
    }
}
