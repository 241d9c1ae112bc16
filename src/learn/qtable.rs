//! The Q-table (docs/design.md §9): ε-greedy selection, the one-step update, and an
//! atomic save/load.
//!
//! # File format (version 1)
//!
//! ```text
//! omni-keeper q-table v1\n                      magic line
//! {"n_states":3689,"n_actions":9,...}\n         one-line JSON header
//! n_states · n_actions little-endian f64         values, row-major by state
//! ```
//!
//! The header holds `n_states`, `n_actions`, `attention` (which state space the
//! table is for), `trials` (how many it was trained on), the [`LearnConfig`]
//! and `checksum`, the FNV-1a 64-bit hash of the value bytes as 16 hex digits.
//! Values are stored as raw bits, so a reload is exact. A file is written with
//! [`crate::io::write_atomic`], so a reader never sees half a table.

use std::path::Path;

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::{LearnConfig, LearnError};

/// The action-value table, `values[s · n_actions + a]`.
#[derive(Debug, Clone, PartialEq)]
pub struct QTable {
    /// Number of states (rows).
    pub n_states: usize,
    /// Number of actions (columns).
    pub n_actions: usize,
    /// `n_states · n_actions` values, row-major by state.
    pub values: Vec<f64>,
}

impl QTable {
    /// A table with every entry `init`.
    pub fn new(n_states: usize, n_actions: usize, init: f64) -> Self {
        Self { n_states, n_actions, values: vec![init; n_states * n_actions] }
    }

    /// The action values of state `s`. Panics if `s` is out of range.
    pub fn row(&self, s: usize) -> &[f64] {
        assert!(s < self.n_states, "state {s} ≥ {}", self.n_states);
        &self.values[s * self.n_actions..(s + 1) * self.n_actions]
    }

    /// `Q(s, a)`.
    pub fn q(&self, s: usize, a: usize) -> f64 {
        self.row(s)[a]
    }

    /// `max_a Q(s, a)`.
    pub fn max_q(&self, s: usize) -> f64 {
        self.row(s).iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The greedy action, ties broken by the lowest index (deterministic: for
    /// evaluation and reports).
    pub fn greedy(&self, s: usize) -> usize {
        let row = self.row(s);
        let m = self.max_q(s);
        row.iter().position(|&v| v == m).unwrap_or(0)
    }

    /// A greedy action with ties broken uniformly at random through `rng` (one
    /// draw when several actions tie, none otherwise). Used while learning, so
    /// an untried state does not always start with action 0.
    pub fn greedy_random_tie<R: Rng + ?Sized>(&self, s: usize, rng: &mut R) -> usize {
        let row = self.row(s);
        let m = self.max_q(s);
        let ties = row.iter().filter(|&&v| v == m).count();
        if ties <= 1 {
            return self.greedy(s);
        }
        let k = rng.random_range(0..ties);
        row.iter().enumerate().filter(|&(_, &v)| v == m).nth(k).map_or(0, |(i, _)| i)
    }

    /// ε-greedy: one uniform draw `u`; if `u < ε` a uniform random action,
    /// else [`QTable::greedy_random_tie`].
    pub fn select<R: Rng + ?Sized>(&self, s: usize, epsilon: f64, rng: &mut R) -> usize {
        if rng.random::<f64>() < epsilon { rng.random_range(0..self.n_actions) } else { self.greedy_random_tie(s, rng) }
    }

    /// One-step Q-learning:
    /// `Q(s,a) ← Q(s,a) + α (r + γ max_a' Q(s',a') − Q(s,a))`, with no bootstrap
    /// term when `next` is `None` (the trial ended, `done`). Returns the TD error.
    pub fn update(&mut self, s: usize, a: usize, reward: f64, next: Option<usize>, alpha: f64, gamma: f64) -> f64 {
        let target = reward + next.map_or(0.0, |s2| gamma * self.max_q(s2));
        assert!(a < self.n_actions, "action {a} ≥ {}", self.n_actions);
        let i = s * self.n_actions + a;
        let td = target - self.row(s)[a];
        self.values[i] += alpha * td;
        td
    }

    /// Checks that the table fits a state space of `n_states` × `n_actions`.
    pub fn check_shape(&self, n_states: usize, n_actions: usize) -> Result<(), LearnError> {
        if self.n_states == n_states && self.n_actions == n_actions {
            Ok(())
        } else {
            Err(LearnError::Shape {
                expected_states: n_states,
                expected_actions: n_actions,
                found_states: self.n_states,
                found_actions: self.n_actions,
            })
        }
    }
}

/// What a saved table was trained for, stored in its header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QMeta {
    /// Whether the table is for the attention-control state space.
    pub attention: bool,
    /// Trials it was trained on.
    pub trials: u64,
    /// The learning parameters used.
    pub config: LearnConfig,
}

/// The magic first line of a Q-table file (without its newline).
pub const Q_MAGIC: &str = "omni-keeper q-table v1";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    n_states: usize,
    n_actions: usize,
    #[serde(flatten)]
    meta: QMeta,
    checksum: String,
}

/// `bytes` as text for a message when they are printable ASCII, else a
/// description (a binary file's first line is noise in a terminal).
fn printable(bytes: &[u8]) -> String {
    if bytes.iter().all(|&b| (0x20..0x7f).contains(&b)) {
        format!("{:?}", String::from_utf8_lossy(bytes))
    } else {
        format!("{} bytes of binary data", bytes.len())
    }
}

/// Writes `table` and `meta` to `path` atomically (format in the module doc).
pub fn save_q(path: &Path, table: &QTable, meta: &QMeta) -> Result<(), LearnError> {
    let mut values = Vec::with_capacity(table.values.len() * 8);
    for v in &table.values {
        values.extend_from_slice(&v.to_le_bytes());
    }
    let header = Header {
        n_states: table.n_states,
        n_actions: table.n_actions,
        meta: meta.clone(),
        checksum: format!("{:016x}", crate::io::fnv1a64(&values)),
    };
    let json = serde_json::to_string(&header).expect("header serializes");
    let mut bytes = Vec::with_capacity(Q_MAGIC.len() + json.len() + 2 + values.len());
    for part in [Q_MAGIC.as_bytes(), b"\n", json.as_bytes(), b"\n", &values] {
        bytes.extend_from_slice(part);
    }
    Ok(crate::io::write_atomic(path, &bytes)?)
}

/// Reads a table written by [`save_q`], checking magic, header, size and
/// checksum.
pub fn load_q(path: &Path) -> Result<(QTable, QMeta), LearnError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            LearnError::Missing { path: p.clone() }
        } else {
            LearnError::Io { path: p.clone(), source }
        }
    })?;
    let line_end = |from: usize| bytes[from..].iter().position(|&b| b == b'\n').map(|i| from + i);
    let magic_end = line_end(0).unwrap_or(bytes.len().min(64));
    if &bytes[..magic_end] != Q_MAGIC.as_bytes() || magic_end == bytes.len() {
        return Err(LearnError::BadMagic { path: p, found: printable(&bytes[..magic_end.min(64)]) });
    }
    let h_start = magic_end + 1;
    let h_end = line_end(h_start)
        .ok_or_else(|| LearnError::BadHeader { path: p.clone(), message: "no end of header line".into() })?;
    let header: Header = serde_json::from_slice(&bytes[h_start..h_end])
        .map_err(|e| LearnError::BadHeader { path: p.clone(), message: e.to_string() })?;
    if header.n_states == 0 || header.n_actions == 0 {
        return Err(LearnError::BadHeader {
            path: p,
            message: format!("{} states × {} actions", header.n_states, header.n_actions),
        });
    }
    let data = &bytes[h_end + 1..];
    let expected = (header.n_states as u64).checked_mul(header.n_actions as u64).and_then(|n| n.checked_mul(8));
    if expected != Some(data.len() as u64) {
        return Err(LearnError::WrongSize {
            path: p,
            expected: expected.unwrap_or(u64::MAX),
            found: data.len() as u64,
            n_states: header.n_states,
            n_actions: header.n_actions,
        });
    }
    let sum = format!("{:016x}", crate::io::fnv1a64(data));
    if sum != header.checksum {
        return Err(LearnError::Corrupt {
            path: p,
            message: format!("checksum {sum}, header says {}", header.checksum),
        });
    }
    let values: Vec<f64> = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(LearnError::Corrupt { path: p, message: format!("value {i} is {}", values[i]) });
    }
    let table = QTable { n_states: header.n_states, n_actions: header.n_actions, values };
    Ok((table, header.meta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::N_ACTIONS;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn every_table_column_is_one_sim_action() {
        use crate::sim::Action;
        for i in 0..N_ACTIONS {
            assert_eq!(Action::from_index(i).map(Action::index), Some(i));
        }
        assert_eq!(Action::from_index(N_ACTIONS), None);
    }

    #[test]
    fn q_update_hand_example() {
        // Q(0,3) = 0.5; next state 1 has max Q = 0.8 (action 2); r = 0.
        // target = 0 + 0.99 · 0.8 = 0.792; TD = 0.792 − 0.5 = 0.292;
        // Q ← 0.5 + 0.25 · 0.292 = 0.573.
        let mut q = QTable::new(2, 9, 0.0);
        q.values[3] = 0.5;
        q.values[9 + 2] = 0.8;
        q.values[9 + 5] = -0.4;
        let td = q.update(0, 3, 0.0, Some(1), 0.25, 0.99);
        assert!((td - 0.292).abs() < 1e-12);
        assert!((q.q(0, 3) - 0.573).abs() < 1e-12);
        // Only that entry changed.
        assert_eq!(q.values.iter().filter(|&&v| v != 0.0).count(), 3);
    }

    #[test]
    fn terminal_update_does_not_bootstrap() {
        // Q(0,0) = 0.5, r = +1, terminal: Q ← 0.5 + 0.25 · (1 − 0.5) = 0.625,
        // whatever Q of any other state holds.
        let mut q = QTable::new(2, 9, 0.0);
        q.values[0] = 0.5;
        q.values[9..].fill(100.0);
        q.update(0, 0, 1.0, None, 0.25, 0.99);
        assert!((q.q(0, 0) - 0.625).abs() < 1e-12);
        // Goal: from 0, r = −1: Q ← 0 + 0.25 · (−1) = −0.25.
        q.update(0, 1, -1.0, None, 0.25, 0.99);
        assert!((q.q(0, 1) + 0.25).abs() < 1e-12);
    }

    #[test]
    fn epsilon_schedule() {
        let c = LearnConfig::default();
        // 1e-12: f64 rounding of the linear interpolation.
        assert!((c.epsilon(0, 1000) - 0.3).abs() < 1e-12);
        assert!((c.epsilon(300, 1000) - 0.16).abs() < 1e-12); // halfway down
        assert!((c.epsilon(600, 1000) - 0.02).abs() < 1e-12);
        assert!((c.epsilon(1000, 1000) - 0.02).abs() < 1e-12);
        assert!((c.epsilon(999, 1000) - 0.02).abs() < 1e-12);
    }

    #[test]
    fn epsilon_greedy_explores_at_rate_epsilon() {
        let mut q = QTable::new(1, 9, 0.0);
        q.values[5] = 1.0;
        let mut rng = StdRng::seed_from_u64(3);
        let n = 10_000;
        let other = (0..n).filter(|_| q.select(0, 0.3, &mut rng) != 5).count();
        // Non-greedy picks: ε · 8/9 = 0.2667; sd √(p(1−p)/n) ≈ 0.0044; 5 sd.
        let share = other as f64 / n as f64;
        assert!((share - 0.3 * 8.0 / 9.0).abs() < 0.022, "{share}");
        assert!((0..100).all(|_| q.select(0, 0.0, &mut rng) == 5));
    }

    #[test]
    fn ties_break_at_random_while_learning_lowest_for_greedy() {
        let q = QTable::new(1, 9, 0.0);
        assert_eq!(q.greedy(0), 0);
        let mut rng = StdRng::seed_from_u64(5);
        let mut hits = [0usize; 9];
        for _ in 0..900 {
            hits[q.greedy_random_tie(0, &mut rng)] += 1;
        }
        assert!(hits.iter().all(|&h| h > 50), "{hits:?}");
    }

    fn trained_table() -> QTable {
        let mut rng = StdRng::seed_from_u64(9);
        let mut q = QTable::new(50, 9, 0.0);
        for v in q.values.iter_mut() {
            *v = rng.random_range(-1.0..1.0);
        }
        q
    }

    fn meta() -> QMeta {
        QMeta { attention: true, trials: 1234, config: LearnConfig::default() }
    }

    #[test]
    fn save_and_reload_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.bin");
        let q = trained_table();
        save_q(&path, &q, &meta()).unwrap();
        let (back, m) = load_q(&path).unwrap();
        assert_eq!(back, q);
        assert_eq!(m, meta());
        assert!((0..q.n_states).all(|s| back.greedy(s) == q.greedy(s)));
        // No temporary file left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Overwrite in place.
        let q2 = QTable::new(50, 9, 0.5);
        save_q(&path, &q2, &meta()).unwrap();
        assert_eq!(load_q(&path).unwrap().0, q2);
        assert!(back.check_shape(50, 9).is_ok());
        assert!(matches!(back.check_shape(425, 9), Err(LearnError::Shape { .. })));
    }

    #[test]
    fn bad_files_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.bin");
        assert!(matches!(load_q(&path), Err(LearnError::Missing { .. })));
        save_q(&path, &trained_table(), &meta()).unwrap();
        let good = std::fs::read(&path).unwrap();

        let bad = dir.path().join("bad.bin");
        std::fs::write(&bad, &good[..good.len() - 13]).unwrap();
        let e = load_q(&bad).unwrap_err();
        assert!(matches!(e, LearnError::WrongSize { found, .. } if found == 50 * 9 * 8 - 13), "{e}");

        let mut flipped = good.clone();
        let n = flipped.len();
        flipped[n - 3] ^= 0x10;
        std::fs::write(&bad, &flipped).unwrap();
        assert!(matches!(load_q(&bad), Err(LearnError::Corrupt { .. })));

        std::fs::write(&bad, b"P6\n640 480\n255\n").unwrap();
        assert!(matches!(load_q(&bad), Err(LearnError::BadMagic { .. })));

        let cut = good.iter().position(|&b| b == b'\n').unwrap() + 20;
        std::fs::write(&bad, &good[..cut]).unwrap();
        assert!(matches!(load_q(&bad), Err(LearnError::BadHeader { .. })));

        std::fs::write(&bad, b"").unwrap();
        assert!(matches!(load_q(&bad), Err(LearnError::BadMagic { .. })));
    }
}
