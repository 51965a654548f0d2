//! The environment's random stream, laid out as numpy's
//! `Generator(PCG64(SeedSequence(seed)))` (reference section 3), so that the
//! terrain of a seed is the reference's bit for bit: numpy's `SeedSequence`
//! hash, PCG64 (XSL-RR 128/64, as `rand_pcg::Lcg128Xsl64`), its 53-bit
//! `uniform`, and its buffered 32-bit Lemire `integers`. Only `normal`
//! differs: numpy's ziggurat is not ported, so the noise stream matches in
//! distribution, not in values.

use rand::RngCore;
use rand_pcg::Lcg128Xsl64;

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut value = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    value = value.wrapping_mul(*hash_const);
    value ^ (value >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// numpy's `SeedSequence(seed).generate_state(n, uint64)` for an integer
/// seed with no spawn key.
pub fn seed_sequence_u64(seed: u64, n: usize) -> Vec<u64> {
    // numpy splits an integer into little-endian 32-bit words, 0 into [0].
    let entropy: Vec<u32> = if seed >> 32 == 0 {
        vec![seed as u32]
    } else {
        vec![seed as u32, (seed >> 32) as u32]
    };
    let mut pool = [0u32; POOL_SIZE];
    let mut hash_const = INIT_A;
    for (i, slot) in pool.iter_mut().enumerate() {
        *slot = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
    }
    for i_src in 0..POOL_SIZE {
        for i_dst in 0..POOL_SIZE {
            if i_src != i_dst {
                let h = hashmix(pool[i_src], &mut hash_const);
                pool[i_dst] = mix(pool[i_dst], h);
            }
        }
    }
    let mut hash_const = INIT_B;
    let words: Vec<u32> = (0..2 * n)
        .map(|i| {
            let mut v = pool[i % POOL_SIZE] ^ hash_const;
            hash_const = hash_const.wrapping_mul(MULT_B);
            v = v.wrapping_mul(hash_const);
            v ^ (v >> XSHIFT)
        })
        .collect();
    words
        .chunks_exact(2)
        .map(|w| u64::from(w[0]) | (u64::from(w[1]) << 32))
        .collect()
}

/// numpy's `Generator(PCG64(SeedSequence(seed)))`, the draws the reference
/// uses.
#[derive(Clone, Debug)]
pub struct NumpyRng {
    pcg: Lcg128Xsl64,
    /// numpy's PCG64 hands out a u64's high half at the next 32-bit draw,
    /// whatever 64-bit draws came in between.
    buffered_u32: Option<u32>,
}

impl NumpyRng {
    pub fn new(seed: u64) -> NumpyRng {
        let w = seed_sequence_u64(seed, 4);
        let state = (u128::from(w[0]) << 64) | u128::from(w[1]);
        let stream = (u128::from(w[2]) << 64) | u128::from(w[3]);
        NumpyRng {
            pcg: Lcg128Xsl64::new(state, stream),
            buffered_u32: None,
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.pcg.next_u64()
    }

    fn next_u32(&mut self) -> u32 {
        if let Some(v) = self.buffered_u32.take() {
            return v;
        }
        let v = self.pcg.next_u64();
        self.buffered_u32 = Some((v >> 32) as u32);
        v as u32
    }

    /// `uniform(low, high)`: `low + (high - low) * (u64 >> 11) * 2^-53`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0);
        low + (high - low) * u
    }

    /// `integers(low, high)`, high exclusive, for spans below 2^32 (numpy's
    /// Lemire rejection on 32-bit draws).
    pub fn integers(&mut self, low: i64, high: i64) -> i64 {
        debug_assert!(high > low && high - low <= 1 << 32);
        let span = (high - low) as u64;
        let mut m = u64::from(self.next_u32()) * span;
        let mut leftover = m & 0xffff_ffff;
        if leftover < span {
            let threshold = (0xffff_ffff - (span - 1)) % span;
            while leftover < threshold {
                m = u64::from(self.next_u32()) * span;
                leftover = m & 0xffff_ffff;
            }
        }
        low + (m >> 32) as i64
    }

    /// `normal(mean, std)` by Box-Muller on two uniforms (not numpy's
    /// ziggurat: same distribution, other values).
    pub fn normal(&mut self, mean: f64, std: f64) -> f64 {
        // 1 - u lies in (0, 1], so the log is finite.
        let u1 = 1.0 - self.uniform(0.0, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        mean + std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_draws_have_the_asked_mean_and_std() {
        let mut rng = NumpyRng::new(11);
        let n = 200_000;
        let draws: Vec<f64> = (0..n).map(|_| rng.normal(0.5, 2.0)).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
        assert!((var.sqrt() - 2.0).abs() < 0.02, "std {}", var.sqrt());
    }

    #[test]
    fn integers_stay_in_range_and_cover_it() {
        let mut rng = NumpyRng::new(3);
        let mut seen = [0usize; 5];
        for _ in 0..5000 {
            let k = rng.integers(5, 10);
            assert!((5..10).contains(&k));
            seen[(k - 5) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 800), "{seen:?}");
    }

    #[test]
    fn a_32_bit_draw_uses_both_halves_of_one_u64() {
        let mut a = NumpyRng::new(5);
        let mut b = NumpyRng::new(5);
        let word = a.next_u64();
        assert_eq!(b.next_u32(), word as u32);
        assert_eq!(b.next_u32(), (word >> 32) as u32);
    }
}
