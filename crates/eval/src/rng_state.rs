//! A random generator's position, saved with a checkpoint so that a resumed run draws the same
//! numbers as one that never stopped.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The position of a [`ChaCha8Rng`]: seed, stream and word position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    seed: [u8; 32],
    stream: u64,
    word_pos: String,
}

impl RngState {
    /// The state of `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            // u128 does not fit JSON numbers.
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// A generator at this position.
    ///
    /// # Errors
    /// A message naming the malformed position.
    pub fn restore(&self) -> Result<ChaCha8Rng, String> {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| format!("bad word_pos `{}`", self.word_pos))?;
        rng.set_word_pos(pos);
        Ok(rng)
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;

    #[test]
    fn a_restored_generator_continues_where_it_was_saved() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let _: u64 = rng.random();
        let state = RngState::of(&rng);
        let json = serde_json::to_string(&state).unwrap();
        let mut back = serde_json::from_str::<RngState>(&json)
            .unwrap()
            .restore()
            .unwrap();
        assert_eq!(rng.random::<u64>(), back.random::<u64>());
        let bad = RngState {
            word_pos: "x".into(),
            ..state
        };
        assert!(bad.restore().unwrap_err().contains("word_pos"));
    }
}
