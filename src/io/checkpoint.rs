//! A versioned binary checkpoint of a simulation state: metadata plus named `f64` arrays.
//!
//! A [`Checkpoint`] holds [`Metadata`] (crate version, model name, grid, time, step,
//! the caller's configuration snapshot, free-form extra JSON) and any number of named
//! `f64` arrays (`v`, `w`, the displacement, ...). [`Checkpoint::write`] stores it
//! atomically ([`super::write_atomic`]); [`Checkpoint::read`] restores it bit for bit
//! (every `f64` keeps its bits: `-0.0`, subnormals, NaN payloads) and rejects a file
//! that is not a checkpoint, comes from a newer format version, is truncated or is
//! corrupt, with an [`Error::Format`] that says which.
//!
//! # Layout of format version 1
//!
//! All integers are unsigned little-endian; offsets in bytes.
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `CMCHKPT\0` ([`MAGIC`]) |
//! | 8 | 4 | format version `u32` ([`FORMAT_VERSION`] = 1) |
//! | 12 | 4 | reserved `u32`, zero |
//! | 16 | 8 | total file length `u64`, trailer included |
//! | 24 | 8 | metadata length `M` (`u64`) |
//! | 32 | `M` | metadata: UTF-8 JSON object ([`Metadata`]) |
//! | `32 + M` | 8 | number of arrays `K` (`u64`) |
//! | | | `K` times: name length `L` (`u64`), `L` bytes UTF-8 name, value count `N` (`u64`), `8 N` bytes of `f64` little-endian |
//! | end − 8 | 8 | FNV-1a 64-bit hash of every preceding byte (`u64`) |
//!
//! Checks on reading, in this order: magic, version, reserved field, declared length
//! against the file length (truncation), checksum, then the structure itself.
//! `docs/outputs.md` describes the format with an example.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::grid::Grid;

/// The first eight bytes of every checkpoint file.
pub const MAGIC: [u8; 8] = *b"CMCHKPT\0";

/// The format version this build writes and the newest it reads.
pub const FORMAT_VERSION: u32 = 1;

/// Bytes before the metadata: magic, version, reserved, total length, metadata length.
const HEADER_LEN: usize = 32;
/// Bytes of the trailing checksum.
const TRAILER_LEN: usize = 8;

/// Description of the state stored in a [`Checkpoint`] (serialised as JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    /// Version of the cardiomech crate that wrote the file (`CARGO_PKG_VERSION`).
    pub crate_version: String,
    /// Name of the model or run kind (e.g. `"aliev-panfilov rigid"`).
    pub model: String,
    /// The grid the fields live on.
    pub grid: Grid,
    /// Simulation time of the state (model time units); stored exactly.
    pub time: f64,
    /// Number of time steps taken to reach `time`.
    pub step: u64,
    /// The caller's configuration snapshot (TOML or JSON text), verbatim.
    pub config: String,
    /// Anything else the caller wants to keep (JSON; `null` if unused).
    #[serde(default)]
    pub extra: serde_json::Value,
}

impl Metadata {
    /// Metadata of a state of `model` on `grid` at `time` after `step` steps, with this
    /// crate's version, an empty configuration and no extra data.
    pub fn new(model: impl Into<String>, grid: Grid, time: f64, step: u64) -> Self {
        Self {
            crate_version: env!("CARGO_PKG_VERSION").to_owned(),
            model: model.into(),
            grid,
            time,
            step,
            config: String::new(),
            extra: serde_json::Value::Null,
        }
    }

    /// Sets the configuration snapshot.
    pub fn with_config(mut self, config: impl Into<String>) -> Self {
        self.config = config.into();
        self
    }

    /// Sets the extra JSON data.
    pub fn with_extra(mut self, extra: serde_json::Value) -> Self {
        self.extra = extra;
        self
    }
}

/// A simulation state: [`Metadata`] and named `f64` arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// What the state is.
    pub meta: Metadata,
    /// Named arrays, in the order they are written. Names must be unique.
    pub arrays: Vec<(String, Vec<f64>)>,
    /// The file it was read from, for error messages.
    source: Option<PathBuf>,
}

impl Checkpoint {
    /// An empty checkpoint with metadata `meta`.
    pub fn new(meta: Metadata) -> Self {
        Self {
            meta,
            arrays: Vec::new(),
            source: None,
        }
    }

    /// Appends the array `name` (builder style).
    pub fn with_array(mut self, name: impl Into<String>, data: Vec<f64>) -> Self {
        self.arrays.push((name.into(), data));
        self
    }

    /// The array called `name`.
    ///
    /// # Errors
    /// [`Error::Format`] naming the file (if read from one) and the arrays present, if
    /// there is no such array.
    pub fn array(&self, name: &str) -> Result<&[f64]> {
        self.arrays
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, data)| data.as_slice())
            .ok_or_else(|| {
                let present: Vec<&str> = self.arrays.iter().map(|(n, _)| n.as_str()).collect();
                self.error(format!(
                    "missing array `{name}` (arrays present: {})",
                    present.join(", ")
                ))
            })
    }

    /// The array called `name`, checked to hold `len` values.
    ///
    /// # Errors
    /// [`Error::Format`] if it is missing or has another length.
    pub fn array_of_len(&self, name: &str, len: usize) -> Result<&[f64]> {
        let data = self.array(name)?;
        if data.len() == len {
            Ok(data)
        } else {
            Err(self.error(format!(
                "array `{name}` has {} values, expected {len}",
                data.len()
            )))
        }
    }

    /// Checks that the stored state lives on `grid`.
    ///
    /// # Errors
    /// [`Error::Format`] naming both grids if the metadata's grid is another one.
    pub fn check_grid(&self, grid: &Grid) -> Result<()> {
        if self.meta.grid == *grid {
            Ok(())
        } else {
            Err(self.error(format!(
                "state on grid {:?}, expected {grid:?}",
                self.meta.grid
            )))
        }
    }

    /// Writes the checkpoint to `path` atomically (see [`super::write_atomic`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the time is not finite; [`Error::Format`] if two
    /// arrays share a name; [`Error::Io`] if the file cannot be written.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.encode(path)?;
        super::write_atomic(path, &bytes)
    }

    /// Reads a checkpoint written by [`Checkpoint::write`].
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read; [`Error::Format`] naming the problem if
    /// it has a bad magic, an unsupported version, is truncated, fails its checksum or
    /// is malformed.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let mut checkpoint = decode(&bytes).map_err(|reason| Error::format(path, reason))?;
        checkpoint.source = Some(path.to_owned());
        Ok(checkpoint)
    }

    fn error(&self, reason: String) -> Error {
        let path = self
            .source
            .clone()
            .unwrap_or_else(|| PathBuf::from("checkpoint"));
        Error::format(path, reason)
    }

    /// The file's bytes (format version [`FORMAT_VERSION`]).
    fn encode(&self, path: &Path) -> Result<Vec<u8>> {
        ensure_finite("checkpoint time", self.meta.time)?;
        for (k, (name, _)) in self.arrays.iter().enumerate() {
            if self.arrays[..k].iter().any(|(n, _)| n == name) {
                return Err(Error::format(
                    path,
                    format!("cannot write checkpoint: duplicate array name `{name}`"),
                ));
            }
        }
        let meta = serde_json::to_vec(&self.meta)
            .map_err(|e| Error::format(path, format!("cannot serialise metadata: {e}")))?;
        let body_len: usize = self
            .arrays
            .iter()
            .map(|(name, data)| 16 + name.len() + 8 * data.len())
            .sum();
        let total = HEADER_LEN + meta.len() + 8 + body_len + TRAILER_LEN;
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&(total as u64).to_le_bytes());
        out.extend_from_slice(&(meta.len() as u64).to_le_bytes());
        out.extend_from_slice(&meta);
        out.extend_from_slice(&(self.arrays.len() as u64).to_le_bytes());
        for (name, data) in &self.arrays {
            out.extend_from_slice(&(name.len() as u64).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&(data.len() as u64).to_le_bytes());
            for x in data {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        let hash = fnv1a64(&out);
        out.extend_from_slice(&hash.to_le_bytes());
        debug_assert_eq!(out.len(), total);
        Ok(out)
    }
}

/// A 64-bit fingerprint of `values` (FNV-1a of their little-endian bits): equal for
/// bitwise equal arrays, to tell cheaply whether a checkpoint belongs to a given field
/// (e.g. the initial condition of a run) without storing the field.
pub fn fingerprint(values: &[f64]) -> u64 {
    values.iter().fold(FNV_OFFSET, |h, x| {
        x.to_le_bytes().iter().fold(h, |h, &b| fnv1a_byte(h, b))
    })
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

fn fnv1a_byte(h: u64, b: u8) -> u64 {
    (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
}

/// A 64-bit digest of `bytes` (FNV-1a, the checksum of the checkpoint format): names the
/// per-configuration caches of an `init` directory
/// ([`crate::study::load_or_run_init`]). Not cryptographic.
pub fn digest(bytes: &[u8]) -> u64 {
    fnv1a64(bytes)
}

/// FNV-1a, 64-bit: `h = (h xor byte) * 0x100000001b3` from `h = 0xcbf29ce484222325`.
/// Any single changed byte changes the hash (each step is a bijection of `h`).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV_OFFSET, |h, &b| fnv1a_byte(h, b))
}

type Decoded<T> = std::result::Result<T, String>;

fn decode(bytes: &[u8]) -> Decoded<Checkpoint> {
    check_envelope(bytes)?;
    let mut cursor = Cursor {
        bytes: &bytes[..bytes.len() - TRAILER_LEN],
        pos: HEADER_LEN - 8,
    };
    let meta_len = cursor.length("metadata length")?;
    let meta_bytes = cursor.take(meta_len, "metadata")?;
    let meta: Metadata = serde_json::from_slice(meta_bytes)
        .map_err(|e| format!("corrupt checkpoint: bad metadata: {e}"))?;
    let g = meta.grid;
    Grid::try_new(g.nx(), g.ny(), g.h(), g.origin())
        .map_err(|e| format!("corrupt checkpoint: invalid grid in metadata: {e}"))?;
    let count = cursor.length("array count")?;
    let mut arrays = Vec::new();
    for _ in 0..count {
        let name = cursor.name()?;
        if arrays.iter().any(|(n, _): &(String, Vec<f64>)| *n == name) {
            return Err(format!("corrupt checkpoint: duplicate array `{name}`"));
        }
        let data = cursor.values(&name)?;
        arrays.push((name, data));
    }
    if cursor.pos != cursor.bytes.len() {
        return Err(format!(
            "corrupt checkpoint: {} unexplained bytes after the last array",
            cursor.bytes.len() - cursor.pos
        ));
    }
    Ok(Checkpoint {
        meta,
        arrays,
        source: None,
    })
}

/// Magic, version, reserved field, declared length and checksum.
fn check_envelope(bytes: &[u8]) -> Decoded<()> {
    let prefix = &bytes[..bytes.len().min(MAGIC.len())];
    if prefix != &MAGIC[..prefix.len()] {
        return Err("not a cardiomech checkpoint (bad magic bytes)".into());
    }
    if bytes.len() < HEADER_LEN + 8 + TRAILER_LEN {
        return Err(format!(
            "truncated checkpoint: {} bytes, shorter than the fixed header",
            bytes.len()
        ));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!(
            "unsupported checkpoint format version {version} (this build reads version {FORMAT_VERSION})"
        ));
    }
    let reserved = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes"));
    if reserved != 0 {
        return Err(format!(
            "corrupt checkpoint: reserved header field is {reserved:#x}, not 0"
        ));
    }
    let declared = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    if declared != bytes.len() as u64 {
        let kind = if declared > bytes.len() as u64 {
            "truncated checkpoint"
        } else {
            "corrupt checkpoint (trailing data or bad length field)"
        };
        return Err(format!(
            "{kind}: header declares {declared} bytes, file has {}",
            bytes.len()
        ));
    }
    let (content, trailer) = bytes.split_at(bytes.len() - TRAILER_LEN);
    let stored = u64::from_le_bytes(trailer.try_into().expect("8 bytes"));
    let computed = fnv1a64(content);
    if stored != computed {
        return Err(format!(
            "checksum mismatch (stored {stored:#018x}, computed {computed:#018x}): the file is corrupt"
        ));
    }
    Ok(())
}

/// Reads the structure after the envelope has been checked.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Decoded<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len())
            .ok_or_else(|| format!("corrupt checkpoint: {what} runs past the end of the file"))?;
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    fn length(&mut self, what: &str) -> Decoded<usize> {
        let raw = u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes"));
        usize::try_from(raw).map_err(|_| format!("corrupt checkpoint: {what} {raw} is too large"))
    }

    fn name(&mut self) -> Decoded<String> {
        let len = self.length("array name length")?;
        let raw = self.take(len, "array name")?;
        String::from_utf8(raw.to_vec())
            .map_err(|_| "corrupt checkpoint: array name is not UTF-8".to_owned())
    }

    fn values(&mut self, name: &str) -> Decoded<Vec<f64>> {
        let what = format!("array `{name}`");
        let n = self.length(&what)?;
        let bytes = n
            .checked_mul(8)
            .ok_or_else(|| format!("corrupt checkpoint: {what} length {n} is too large"))?;
        let raw = self.take(bytes, &what)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let grid = Grid::try_new(4, 5, 0.25, [-1.0, 2.5]).unwrap();
        let meta = Metadata::new("test model", grid, 0.1 + 0.2, 12_345)
            .with_config("[electrics]\ndt = 0.02\n")
            .with_extra(serde_json::json!({ "beta": 0.15 }));
        let special = vec![
            -0.0,
            0.0,
            f64::MIN_POSITIVE / 3.0, // subnormal
            -5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::from_bits(0x7ff8_0000_dead_beef), // NaN with a payload
            1.0 / 3.0,
        ];
        Checkpoint::new(meta)
            .with_array("v", (0..20).map(|k| (k as f64 * 0.37).sin()).collect())
            .with_array("special", special)
            .with_array("empty", Vec::new())
    }

    fn bits(c: &Checkpoint) -> Vec<(String, Vec<u64>)> {
        c.arrays
            .iter()
            .map(|(n, d)| (n.clone(), d.iter().map(|x| x.to_bits()).collect()))
            .collect()
    }

    fn reason(bytes: &[u8]) -> String {
        decode(bytes).expect_err("must be rejected")
    }

    #[test]
    fn round_trip_is_bitwise() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.ckpt");
        let original = sample();
        original.write(&path).unwrap();
        let back = Checkpoint::read(&path).unwrap();
        assert_eq!(bits(&back), bits(&original));
        assert_eq!(back.meta.time.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(back.meta.grid, original.meta.grid);
        assert_eq!(back.meta.step, 12_345);
        assert_eq!(back.meta.config, original.meta.config);
        assert_eq!(back.meta.extra, original.meta.extra);
        assert_eq!(back.meta.crate_version, env!("CARGO_PKG_VERSION"));
        assert_eq!(
            back.array_of_len("v", 20).unwrap(),
            original.array("v").unwrap()
        );
        // rewriting over an existing file works and leaves no temporary behind
        back.write(&path).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn fingerprint_is_the_hash_of_the_bytes_and_sees_every_bit() {
        let values = [1.5, -0.0, f64::MIN_POSITIVE / 3.0, 1.0 / 3.0];
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(fingerprint(&values), fnv1a64(&bytes));
        // FNV-1a of the empty input is the offset basis; of "a", the published 0xaf63dc4c8601ec8c
        assert_eq!(fingerprint(&[]), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        for k in 0..values.len() {
            for bit in [0, 31, 63] {
                let mut changed = values;
                changed[k] = f64::from_bits(changed[k].to_bits() ^ (1 << bit));
                assert_ne!(fingerprint(&changed), fingerprint(&values), "{k} {bit}");
            }
        }
    }

    #[test]
    fn times_round_trip_exactly_through_json() {
        let grid = Grid::try_new(4, 4, 1.0, [0.0; 2]).unwrap();
        for t in [
            599.999_999_999_999_9,
            1e-310,
            2.0f64.powi(-1074),
            123.456e200,
        ] {
            let c = Checkpoint::new(Metadata::new("m", grid, t, 0));
            let back = decode(&c.encode(Path::new("x")).unwrap()).unwrap();
            assert_eq!(back.meta.time.to_bits(), t.to_bits(), "{t:e}");
        }
    }

    #[test]
    fn truncated_files_are_rejected_as_truncated() {
        let bytes = sample().encode(Path::new("x")).unwrap();
        for len in [
            0,
            3,
            8,
            11,
            20,
            39,
            40,
            100,
            bytes.len() / 2,
            bytes.len() - 8,
            bytes.len() - 1,
        ] {
            let r = reason(&bytes[..len]);
            assert!(r.contains("truncated"), "length {len}: {r}");
        }
    }

    #[test]
    fn every_flipped_byte_is_detected() {
        let bytes = sample().encode(Path::new("x")).unwrap();
        for k in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[k] ^= 0x10;
            let r = reason(&bad);
            let expected = match k {
                0..=7 => "bad magic",
                8..=11 => "unsupported checkpoint format version",
                12..=15 => "reserved",
                16..=23 => "header declares",
                _ => "checksum mismatch",
            };
            assert!(r.contains(expected), "byte {k}: {r}");
        }
    }

    #[test]
    fn wrong_magic_future_version_and_trailing_data() {
        let bytes = sample().encode(Path::new("x")).unwrap();
        assert!(reason(b"\x93NUMPY\x01\x00 not a checkpoint").contains("bad magic"));
        let mut future = bytes.clone();
        future[8..12].copy_from_slice(&2u32.to_le_bytes());
        let r = reason(&future);
        assert!(
            r.contains("version 2") && r.contains("reads version 1"),
            "{r}"
        );
        let mut longer = bytes.clone();
        longer.extend_from_slice(b"junk");
        assert!(reason(&longer).contains("trailing data"));
    }

    #[test]
    fn file_errors_name_the_path_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cut.ckpt");
        let bytes = sample().encode(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
        let err = Checkpoint::read(&path).unwrap_err();
        assert!(matches!(err, Error::Format { .. }));
        let msg = err.to_string();
        assert!(
            msg.contains("cut.ckpt") && msg.contains("truncated"),
            "{msg}"
        );
        let missing = Checkpoint::read(dir.path().join("absent.ckpt")).unwrap_err();
        assert!(matches!(missing, Error::Io { .. }));
    }

    #[test]
    fn missing_or_misshapen_arrays_and_bad_input_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.ckpt");
        sample().write(&path).unwrap();
        let c = Checkpoint::read(&path).unwrap();
        let msg = c.array("w").unwrap_err().to_string();
        assert!(
            msg.contains("s.ckpt")
                && msg.contains("missing array `w`")
                && msg.contains("v, special, empty"),
            "{msg}"
        );
        let msg = c.array_of_len("v", 21).unwrap_err().to_string();
        assert!(msg.contains("20 values, expected 21"), "{msg}");
        let dup = sample().with_array("v", vec![1.0]);
        assert!(dup
            .write(&path)
            .unwrap_err()
            .to_string()
            .contains("duplicate"));
        let mut nan_time = sample();
        nan_time.meta.time = f64::NAN;
        assert!(matches!(
            nan_time.write(&path),
            Err(Error::InvalidParameter { .. })
        ));
        // the failed writes left the good file in place
        assert_eq!(bits(&Checkpoint::read(&path).unwrap()), bits(&sample()));
    }
}
