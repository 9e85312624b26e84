//! Named random streams: one ChaCha8 stream per (seed, owner, purpose).
//!
//! Every stream is keyed by the run seed and selected with ChaCha's 64-bit
//! stream id, built from the owner (a robot index, or [`GLOBAL`]) and the
//! purpose. Adding a robot or a new purpose therefore never shifts the
//! numbers any existing stream produces.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is used for. The discriminants are part of the
/// reproducibility contract: never renumber, only append.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Purpose {
    /// Random-walk headings of one robot.
    Heading = 0,
    /// The Wait-state foraging decisions of one robot.
    Decision = 1,
    /// The response exponent n of one robot.
    Exponent = 2,
    /// Start positions (global).
    Placement = 3,
    /// Food positions (global).
    Food = 4,
    /// Policy-internal noise of one robot (ARTM's attractor selection).
    Threshold = 5,
    /// The physics' slip of one robot's in-place turns.
    Slip = 6,
}

/// Owner id of the global streams.
pub const GLOBAL: u32 = u32::MAX;

/// The stream for `(seed, owner, purpose)`.
pub fn stream(seed: u64, owner: u32, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((owner as u64) << 8) | purpose as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_independent_of_each_other() {
        let a: u64 = stream(7, 0, Purpose::Heading).random();
        let b: u64 = stream(7, 1, Purpose::Heading).random();
        let c: u64 = stream(7, 0, Purpose::Decision).random();
        let a2: u64 = stream(7, 0, Purpose::Heading).random();
        assert_eq!(a, a2);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }
}
