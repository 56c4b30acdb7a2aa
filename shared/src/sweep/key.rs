//! Case keys: a stable 64-bit hash of everything that decides a case's result.
//!
//! The hash is ours (so that it never changes with a dependency): FNV-1a 64 over a canonical byte
//! string, then SplitMix64's finaliser so that every bit of the key depends on every input bit.
//! The canonical string of a value is built from its `serde_json::Value` (so a new configuration
//! field enters the key without code here), with object keys sorted, every value tagged with its
//! kind and strings and containers length-prefixed (so no two values share an encoding), and
//! floats written as the bits of the IEEE double (−0 as +0): no decimal formatting involved.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

use crate::config::CaseConfig;

/// FNV-1a 64 of `bytes`, without the avalanche: a stable name for a path (the run id).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Hasher(Hasher::OFFSET);
    h.write(bytes);
    h.0
}

/// FNV-1a 64 with a final avalanche; feed it with the `write_*` methods.
#[derive(Clone, Debug)]
pub(crate) struct Hasher(u64);

impl Hasher {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    /// A hasher for the domain `tag` (so a case key and a sweep hash never coincide by design).
    pub(crate) fn new(tag: &str) -> Self {
        let mut h = Self(Self::OFFSET);
        h.write_str(tag);
        h
    }

    pub(crate) fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(Self::PRIME);
        }
    }

    pub(crate) fn write_u32(&mut self, v: u32) {
        self.write(&v.to_le_bytes());
    }

    pub(crate) fn write_u64(&mut self, v: u64) {
        self.write(&v.to_le_bytes());
    }

    pub(crate) fn write_f64(&mut self, v: f64) {
        let v = if v == 0.0 { 0.0 } else { v };
        self.write_u64(v.to_bits());
    }

    pub(crate) fn write_str(&mut self, s: &str) {
        self.write_u64(s.len() as u64);
        self.write(s.as_bytes());
    }

    /// The canonical encoding of a JSON value.
    pub(crate) fn write_value(&mut self, v: &Value) {
        match v {
            Value::Null => self.write(b"n"),
            Value::Bool(b) => self.write(if *b { b"t" } else { b"f" }),
            Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    self.write(b"u");
                    self.write_u64(u);
                } else if let Some(i) = n.as_i64() {
                    self.write(b"i");
                    self.write_u64(i as u64);
                } else {
                    self.write(b"d");
                    self.write_f64(n.as_f64().unwrap_or(f64::NAN));
                }
            }
            Value::String(s) => {
                self.write(b"s");
                self.write_str(s);
            }
            Value::Array(a) => {
                self.write(b"a");
                self.write_u64(a.len() as u64);
                a.iter().for_each(|x| self.write_value(x));
            }
            Value::Object(o) => {
                self.write(b"o");
                self.write_u64(o.len() as u64);
                let mut fields: Vec<(&String, &Value)> = o.iter().collect();
                fields.sort_by(|a, b| a.0.cmp(b.0));
                for (k, x) in fields {
                    self.write_str(k);
                    self.write_value(x);
                }
            }
        }
    }

    /// The canonical encoding of a case configuration, without the settings that change a case's
    /// work but never its result: `fidelity.reductions.broad_phase` (a test checks it to the
    /// bit), so that switching it neither runs a case again nor refuses a run folder.
    pub(crate) fn write_config(&mut self, cfg: &CaseConfig) {
        // A struct of numbers, booleans, strings and options: serialising it cannot fail.
        let mut v = serde_json::to_value(cfg).unwrap_or(Value::Null);
        if let Some(r) = v.pointer_mut("/fidelity/reductions").and_then(Value::as_object_mut) {
            r.remove("broad_phase");
        }
        self.write_value(&v);
    }

    pub(crate) fn finish(&self) -> u64 {
        // SplitMix64's finaliser (Steele, Lea & Flood 2014).
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// The key of a case: a stable hash of the model version, the case's resolved configuration (its
/// parameter point's, with `tuft.tufts` left out: how many tufts a sweep has does not change one
/// case; nor does the broad phase, which `Hasher::write_config` leaves out), the tuft seed and
/// the layer. Written as 16 lowercase hex digits; in human-readable
/// serde formats (JSON, TOML) as that string, in binary ones (bincode) as the `u64`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CaseKey(pub u64);

impl CaseKey {
    /// The key of layer `layer` of the tuft with seed `seed` at a point whose resolved
    /// configuration is `cfg`, under model version `model_version`.
    pub fn new(model_version: u32, cfg: &CaseConfig, seed: u64, layer: u32) -> Self {
        Self::of_point(&Self::point_hasher(model_version, cfg), seed, layer)
    }

    /// The hasher after the parts shared by every case of a point.
    pub(crate) fn point_hasher(model_version: u32, cfg: &CaseConfig) -> Hasher {
        let mut h = Hasher::new("tuftsweep case key");
        h.write_u32(model_version);
        let mut cfg = cfg.clone();
        cfg.tuft.tufts = 0;
        h.write_config(&cfg);
        h
    }

    /// The key of one case from its point's hasher.
    pub(crate) fn of_point(point: &Hasher, seed: u64, layer: u32) -> Self {
        let mut h = point.clone();
        h.write_u64(seed);
        h.write_u32(layer);
        Self(h.finish())
    }
}

impl fmt::Display for CaseKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

/// A string that is not a case key.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("not a case key: expected 16 hex digits, found {found:?}")]
pub struct ParseKeyError {
    /// The string.
    pub found: String,
}

impl FromStr for CaseKey {
    type Err = ParseKeyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ParseKeyError { found: s.to_string() };
        if s.len() != 16 || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(bad());
        }
        u64::from_str_radix(s, 16).map(CaseKey).map_err(|_| bad())
    }
}

impl Serialize for CaseKey {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            s.collect_str(self)
        } else {
            s.serialize_u64(self.0)
        }
    }
}

impl<'de> Deserialize<'de> for CaseKey {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if d.is_human_readable() {
            let s = String::deserialize(d)?;
            s.parse().map_err(serde::de::Error::custom)
        } else {
            u64::deserialize(d).map(CaseKey)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_and_parse_are_inverse() {
        let k = CaseKey(0x00ab_cdef_0123_4567);
        assert_eq!(k.to_string(), "00abcdef01234567");
        assert_eq!("00abcdef01234567".parse::<CaseKey>(), Ok(k));
        assert_eq!("00ABCDEF01234567".parse::<CaseKey>(), Ok(k));
        for bad in ["", "abc", "00abcdef012345678", "00abcdef0123456g", "+0abcdef01234567"] {
            assert!(bad.parse::<CaseKey>().is_err(), "{bad}");
        }
        assert_eq!(serde_json::to_string(&k).unwrap(), "\"00abcdef01234567\"");
        assert_eq!(serde_json::from_str::<CaseKey>("\"00abcdef01234567\"").unwrap(), k);
    }

    /// An accidental change of the hash, the canonical encoding or the default configuration
    /// changes this literal: every case of every run folder made before would run again. A
    /// deliberate change of the default configuration (a new field, a new default) changes it
    /// too: update the literal then. Bump `sim::MODEL_VERSION` when the code changes the results
    /// of a given configuration; a new default value alone does not (the key hashes the values).
    #[test]
    fn the_key_of_a_fixed_case_is_fixed() {
        let k = CaseKey::new(1, &CaseConfig::default(), 42, 7);
        assert_eq!(k.to_string(), "c117220661b59e19");
    }

    #[test]
    fn the_key_changes_with_every_input() {
        let cfg = CaseConfig::default();
        let base = CaseKey::new(1, &cfg, 42, 7);
        assert_ne!(CaseKey::new(2, &cfg, 42, 7), base);
        assert_ne!(CaseKey::new(1, &cfg, 43, 7), base);
        assert_ne!(CaseKey::new(1, &cfg, 42, 8), base);
        let changed = |f: &dyn Fn(&mut CaseConfig)| {
            let mut c = cfg.clone();
            f(&mut c);
            CaseKey::new(1, &c, 42, 7)
        };
        assert_ne!(changed(&|c| c.machine.taker_in_speed_rpm = 700.000_000_000_1), base);
        assert_ne!(changed(&|c| c.machine.gauge_thou = 10.0), base);
        assert_ne!(changed(&|c| c.machine.layers = 40), base);
        assert_ne!(changed(&|c| c.machine.lx_slope = Some(1.0)), base);
        assert_ne!(changed(&|c| c.tuft.seed = 2), base);
        assert_ne!(changed(&|c| c.fidelity.substeps = 2), base);
        assert_ne!(changed(&|c| c.fidelity.reductions.split_islands = false), base);
        // A knob left out of the written configuration at its default still enters the key when set.
        assert_ne!(changed(&|c| c.fidelity.hooking = crate::config::Hooking::Swept), base);
        assert_ne!(changed(&|c| c.fidelity.elimination_reuse_rad = 0.002), base);
        assert_ne!(changed(&|c| c.solver.time_limit = Some(1.0)), base);
        assert_ne!(changed(&|c| c.solver.method = crate::lcp::Method::Lemke), base);
        assert_ne!(changed(&|c| c.tuft.box_mm[2] = 0.4), base);
        // How many tufts the sweep has does not change a case, nor does the broad phase.
        assert_eq!(changed(&|c| c.tuft.tufts = 3), base);
        assert_eq!(changed(&|c| c.fidelity.reductions.broad_phase = false), base);
        // −0 and +0 are the same number.
        let mut h1 = Hasher::new("t");
        h1.write_f64(0.0);
        let mut h2 = Hasher::new("t");
        h2.write_f64(-0.0);
        assert_eq!(h1.finish(), h2.finish());
    }

    #[test]
    fn the_canonical_encoding_does_not_alias() {
        let hash = |v: Value| {
            let mut h = Hasher::new("t");
            h.write_value(&v);
            h.finish()
        };
        use serde_json::json;
        assert_ne!(hash(json!(["ab", "c"])), hash(json!(["a", "bc"])));
        assert_ne!(hash(json!({"a": 1})), hash(json!({"a": 1.0})));
        assert_ne!(hash(json!([[1], 2])), hash(json!([[1, 2]])));
        assert_eq!(hash(json!({"a": 1, "b": 2})), hash(json!({"b": 2, "a": 1})));
        assert_ne!(hash(json!(null)), hash(json!(false)));
    }
}
