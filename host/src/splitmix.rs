//! SplitMix64, the seed mixer every derived seed of the host goes through
//! (the trainer's RNG streams, a replaced worker's environment seeds).

/// One SplitMix64 step: a bijection of u64 that scatters nearby inputs.
pub fn splitmix64(z: u64) -> u64 {
    let z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
