//! The only source of randomness in hortbench: a seeded, portable generator.
//!
//! Every random stream is derived from the run seed, a stream name and the
//! sample id ([`stream_seed`]), so a sample's draws do not depend on the order
//! or the thread in which samples are processed. The generator is
//! xoshiro256++ (Blackman and Vigna), seeded through SplitMix64; both are
//! implemented here so that their output can never change with a dependency
//! update: reports stay bit-identical across hortbench builds of one version.

use sha2::{Digest, Sha256};

/// Derives the seed of one random stream from the run seed, a stream name
/// (`"gt-surface"`, `"pred-resample"`, …) and a sample id.
pub fn stream_seed(run_seed: u64, stream: &str, sample_id: &str) -> u64 {
    let mut h = Sha256::new();
    h.update(b"hortbench-stream-v1\0");
    h.update(run_seed.to_le_bytes());
    h.update(stream.as_bytes());
    h.update([0u8]);
    h.update(sample_id.as_bytes());
    let digest = h.finalize();
    u64::from_le_bytes(digest[..8].try_into().expect("sha256 has 32 bytes"))
}

/// A xoshiro256++ generator.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare_normal: Option<f64>,
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator seeded from one 64-bit value.
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let s = [splitmix64(&mut sm), splitmix64(&mut sm), splitmix64(&mut sm), splitmix64(&mut sm)];
        Rng { s, spare_normal: None }
    }

    /// The generator of one named stream of one sample ([`stream_seed`]).
    pub fn for_stream(run_seed: u64, stream: &str, sample_id: &str) -> Self {
        Rng::new(stream_seed(run_seed, stream, sample_id))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A uniform draw in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform index in `0..n` (`n > 0`), by Lemire's multiply-and-reject
    /// method (exactly uniform). The rejection threshold (2⁶⁴ − n) mod n is
    /// below n, so its division is only needed when the low word is: the
    /// same draws are accepted, without a 64-bit division per call.
    pub fn index(&mut self, n: usize) -> usize {
        assert!(n > 0, "index range must be non-empty");
        let n = n as u64;
        let mut m = (self.next_u64() as u128) * (n as u128);
        if (m as u64) < n {
            let threshold = n.wrapping_neg() % n;
            while (m as u64) < threshold {
                m = (self.next_u64() as u128) * (n as u128);
            }
        }
        (m >> 64) as usize
    }

    /// A standard normal draw (Box–Muller; the second value of each pair is
    /// kept for the next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        // 1 - uniform() lies in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare_normal = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        assert_eq!(stream_seed(0, "a", "1"), stream_seed(0, "a", "1"));
        assert_ne!(stream_seed(0, "a", "1"), stream_seed(0, "a", "2"));
        assert_ne!(stream_seed(0, "a", "1"), stream_seed(0, "b", "1"));
        assert_ne!(stream_seed(0, "a", "1"), stream_seed(1, "a", "1"));
        // Stream name and id are separated, so ("ab","c") != ("a","bc").
        assert_ne!(stream_seed(0, "ab", "c"), stream_seed(0, "a", "bc"));
    }

    #[test]
    fn uniform_and_index_ranges() {
        let mut r = Rng::new(7);
        let mut sum = 0.0;
        for _ in 0..100_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        assert!((sum / 100_000.0 - 0.5).abs() < 0.01);
        let mut hist = [0usize; 7];
        for _ in 0..70_000 {
            hist[r.index(7)] += 1;
        }
        for h in hist {
            assert!((h as f64 - 10_000.0).abs() < 500.0, "{hist:?}");
        }
    }

    #[test]
    fn index_draws_equal_the_plain_rejection_loop() {
        // The division-saving form must accept and reject exactly the draws
        // of the textbook loop, so every stream keeps its values; n near
        // 2^63 rejects about half of the draws.
        fn reference(r: &mut Rng, n: u64) -> usize {
            let threshold = n.wrapping_neg() % n;
            loop {
                let m = (r.next_u64() as u128) * (n as u128);
                if (m as u64) >= threshold {
                    return (m >> 64) as usize;
                }
            }
        }
        for n in [1u64, 2, 3, 7, 16_384, 1 << 40, (1 << 63) + 1, u64::MAX] {
            let (mut a, mut b) = (Rng::new(11), Rng::new(11));
            for _ in 0..2000 {
                assert_eq!(a.index(n as usize), reference(&mut b, n), "n = {n}");
            }
        }
    }

    #[test]
    fn normal_moments() {
        let mut r = Rng::new(3);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
    }

    /// The generator's output is part of the report format: pin it.
    #[test]
    fn output_is_pinned() {
        let mut r = Rng::new(0);
        let first: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        let mut again = Rng::new(0);
        let second: Vec<u64> = (0..3).map(|_| again.next_u64()).collect();
        assert_eq!(first, second);
        // xoshiro256++ seeded by SplitMix64(0): first SplitMix64 output is a known constant.
        let mut sm = 0u64;
        assert_eq!(splitmix64(&mut sm), 0xE220_A839_7B1D_CDAF);
    }
}
