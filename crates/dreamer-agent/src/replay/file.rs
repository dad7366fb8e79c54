//! The replay file: little-endian binary, `LDRPLAY1`, then `n_rays`, `capacity` and the
//! episode count as u64, then each episode as its length (u64), its scans (u16 millimetres)
//! and its poses, actions, rewards and discounts (f32).

use std::io::{Read, Write};
use std::path::Path;

use super::{Episode, Replay};
use crate::AgentError;

const MAGIC: &[u8; 8] = b"LDRPLAY1";

impl Replay {
    /// Writes the replay to `out` (little-endian binary, `LDRPLAY1`).
    pub fn write(&self, out: &mut impl Write) -> std::io::Result<()> {
        out.write_all(MAGIC)?;
        for v in [
            self.n_rays as u64,
            self.capacity,
            self.episodes.len() as u64,
        ] {
            out.write_all(&v.to_le_bytes())?;
        }
        for e in &self.episodes {
            out.write_all(&(e.len() as u64).to_le_bytes())?;
            let mut buf = Vec::with_capacity(e.scans.len() * 2 + e.len() * 28);
            buf.extend(e.scans.iter().flat_map(|v| v.to_le_bytes()));
            let floats = e
                .poses
                .iter()
                .flatten()
                .chain(e.actions.iter().flatten())
                .chain(&e.rewards)
                .chain(&e.discounts);
            buf.extend(floats.flat_map(|v| v.to_le_bytes()));
            out.write_all(&buf)?;
        }
        Ok(())
    }

    /// Saves to `path` atomically.
    ///
    /// # Errors
    /// [`AgentError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), AgentError> {
        let mut bytes = Vec::new();
        self.write(&mut bytes).expect("writing to memory");
        nn::checkpoint::write_atomic(path, &bytes).map_err(|e| AgentError::io(path, e))
    }

    /// Reads a replay written by [`Replay::write`].
    ///
    /// Nothing in the file is trusted: every size is checked with overflow-free arithmetic and
    /// every buffer grows only as bytes actually arrive, so a corrupt header cannot ask for a
    /// huge allocation; values a writer never stores (an empty episode, a non-finite pose,
    /// action or reward, a discount other than 0 or 1) are refused.
    ///
    /// # Errors
    /// [`AgentError::Replay`] for a file that is not a replay, is truncated or is corrupt.
    pub fn read(input: &mut impl Read) -> Result<Self, AgentError> {
        let bad = |why: String| AgentError::Replay(format!("malformed replay file: {why}"));
        let mut magic = [0u8; 8];
        input
            .read_exact(&mut magic)
            .map_err(|_| bad("too short".into()))?;
        if &magic != MAGIC {
            return Err(bad("wrong magic (not an LDRPLAY1 file)".into()));
        }
        let mut header = [0u64; 3];
        for v in &mut header {
            *v = read_u64(input).ok_or_else(|| bad("truncated header".into()))?;
        }
        let [n_rays, capacity, n_eps] = header;
        let n_rays = usize::try_from(n_rays)
            .ok()
            .filter(|&n| n > 0 && n <= MAX_RAYS)
            .ok_or_else(|| bad(format!("n_rays {n_rays} out of range 1..={MAX_RAYS}")))?;
        let mut replay = Replay::new(n_rays, capacity);
        for k in 0..n_eps {
            let len = read_u64(input)
                .ok_or_else(|| bad(format!("truncated before episode {k} of {n_eps}")))?;
            // 2 bytes a ray and 28 bytes of pose, action, reward and discount a step.
            let step_bytes = n_rays as u64 * 2 + 28;
            let need = len
                .checked_mul(step_bytes)
                .filter(|_| len > 0 && len <= MAX_EPISODE_STEPS)
                .ok_or_else(|| bad(format!("episode {k}: length {len} out of range")))?;
            let mut raw = Vec::new();
            input
                .by_ref()
                .take(need)
                .read_to_end(&mut raw)
                .map_err(|e| bad(format!("episode {k}: {e}")))?;
            if raw.len() as u64 != need {
                return Err(bad(format!(
                    "truncated episode {k}: {} of {need} bytes",
                    raw.len()
                )));
            }
            let episode = decode_episode(&raw, len as usize, n_rays)
                .map_err(|why| bad(format!("episode {k}: {why}")))?;
            replay.add(episode);
        }
        Ok(replay)
    }

    /// Loads a replay saved by [`Replay::save`].
    ///
    /// # Errors
    /// [`AgentError::Io`] or [`AgentError::Replay`].
    pub fn load(path: &Path) -> Result<Self, AgentError> {
        let bytes = std::fs::read(path).map_err(|e| AgentError::io(path, e))?;
        Replay::read(&mut bytes.as_slice()).map_err(|e| match e {
            AgentError::Replay(why) => AgentError::Replay(format!("{}: {why}", path.display())),
            other => other,
        })
    }
}

/// The most rays a stored scan may have (a header asking for more is corrupt).
const MAX_RAYS: usize = 1 << 16;
/// The most steps an episode may have (about 6 days of driving at 30 ms a step).
const MAX_EPISODE_STEPS: u64 = 1 << 24;

fn read_u64(input: &mut impl Read) -> Option<u64> {
    let mut b = [0u8; 8];
    input.read_exact(&mut b).ok()?;
    Some(u64::from_le_bytes(b))
}

/// An episode of `len` steps from its stored bytes (exactly `len · (2·n_rays + 28)` of them).
fn decode_episode(raw: &[u8], len: usize, n_rays: usize) -> Result<Episode, String> {
    let (scan_bytes, rest) = raw.split_at(len * n_rays * 2);
    let scans = scan_bytes
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let f: Vec<f32> = rest
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let (poses, f) = f.split_at(3 * len);
    let (actions, f) = f.split_at(2 * len);
    let (rewards, discounts) = f.split_at(len);
    for (what, values) in [("pose", poses), ("action", actions), ("reward", rewards)] {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(format!("non-finite {what} {v}"));
        }
    }
    if let Some(d) = discounts.iter().find(|&&d| d != 0.0 && d != 1.0) {
        return Err(format!("discount {d} is neither 0 nor 1"));
    }
    Ok(Episode {
        scans,
        poses: poses.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        actions: actions.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
        rewards: rewards.to_vec(),
        discounts: discounts.to_vec(),
    })
}
