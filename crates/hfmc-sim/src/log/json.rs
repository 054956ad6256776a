//! JSON encoding of the messages into reused buffers: numbers in shortest round-trip form,
//! a non-finite number an error naming the topic and field.

use std::io::Write;

use super::TOPIC_TF;
use super::records::FramePose;
use crate::error::{Error, Result};

/// A tiny JSON object writer into a reused buffer. Numbers in Rust's shortest round-trip
/// form; a non-finite number is an error naming the field.
pub(super) struct Json<'b> {
    buf: &'b mut Vec<u8>,
    topic: &'static str,
    first: bool,
}

impl<'b> Json<'b> {
    pub(super) fn new(buf: &'b mut Vec<u8>, topic: &'static str) -> Self {
        buf.clear();
        Self {
            buf,
            topic,
            first: true,
        }
    }

    pub(super) fn open_with_t(&mut self, t: f64) -> Result<()> {
        self.buf.push(b'{');
        self.number("t", t)
    }

    pub(super) fn close(&mut self) {
        self.buf.push(b'}');
    }

    fn key(&mut self, key: &str) {
        if !self.first {
            self.buf.push(b',');
        }
        self.first = false;
        self.buf.push(b'"');
        self.buf.extend_from_slice(key.as_bytes());
        self.buf.extend_from_slice(b"\":");
    }

    pub(super) fn number(&mut self, key: &'static str, x: f64) -> Result<()> {
        self.key(key);
        write_f64(self.buf, x).map_err(|()| Error::LogNonFinite {
            topic: self.topic,
            field: key.to_string(),
            value: x,
        })
    }

    /// `x`, or `null` when `null` is set (a value that does not exist, such as the cone
    /// margin in flight).
    pub(super) fn number_or_null(&mut self, key: &'static str, x: f64, null: bool) -> Result<()> {
        if null {
            self.key(key);
            self.buf.extend_from_slice(b"null");
            Ok(())
        } else {
            self.number(key, x)
        }
    }

    pub(super) fn string(&mut self, key: &'static str, s: &str) {
        self.key(key);
        write_json_string(self.buf, s);
    }

    pub(super) fn integer(&mut self, key: &'static str, x: u64) {
        self.key(key);
        write_u64(self.buf, x);
    }

    /// The message `{"t": t, …}` of `topic` in `buf`: `fields` writes what follows `t`.
    pub(super) fn message(
        buf: &'b mut Vec<u8>,
        topic: &'static str,
        t: f64,
        fields: impl FnOnce(&mut Self) -> Result<()>,
    ) -> Result<()> {
        let mut j = Self::new(buf, topic);
        j.open_with_t(t)?;
        fields(&mut j)?;
        j.close();
        Ok(())
    }

    /// [`array`](Self::array) of each `(key, values)` in turn.
    pub(super) fn arrays(&mut self, fields: &[(&'static str, &[f64])]) -> Result<()> {
        for &(key, xs) in fields {
            self.array(key, xs)?;
        }
        Ok(())
    }

    pub(super) fn array(&mut self, key: &'static str, xs: &[f64]) -> Result<()> {
        self.key(key);
        self.buf.push(b'[');
        for (i, &x) in xs.iter().enumerate() {
            if i > 0 {
                self.buf.push(b',');
            }
            write_f64(self.buf, x).map_err(|()| Error::LogNonFinite {
                topic: self.topic,
                field: format!("{key}[{i}]"),
                value: x,
            })?;
        }
        self.buf.push(b']');
        Ok(())
    }
}

/// Appends `x` in Rust's shortest round-trip form, which is valid JSON for finite numbers
/// (`1.0`, `-0.5`, `1e-7`, `1.5e300`).
pub(super) fn write_f64(buf: &mut Vec<u8>, x: f64) -> std::result::Result<(), ()> {
    if !x.is_finite() {
        return Err(());
    }
    // Writing to a Vec cannot fail.
    let _ = write!(buf, "{x:?}");
    Ok(())
}

pub(super) fn write_u64(buf: &mut Vec<u8>, x: u64) {
    let _ = write!(buf, "{x}");
}

/// Appends `s` as a JSON string literal.
pub(super) fn write_json_string(buf: &mut Vec<u8>, s: &str) {
    buf.push(b'"');
    for &b in s.as_bytes() {
        match b {
            b'"' => buf.extend_from_slice(b"\\\""),
            b'\\' => buf.extend_from_slice(b"\\\\"),
            b'\n' => buf.extend_from_slice(b"\\n"),
            b'\r' => buf.extend_from_slice(b"\\r"),
            b'\t' => buf.extend_from_slice(b"\\t"),
            0..=0x1f => {
                let _ = write!(buf, "\\u{b:04x}");
            }
            _ => buf.push(b),
        }
    }
    buf.push(b'"');
}

pub(super) fn write_frame_transforms(
    buf: &mut Vec<u8>,
    frames: &[FramePose<'_>],
    time_ns: u64,
) -> Result<()> {
    const XYZW: [&str; 4] = ["x", "y", "z", "w"];
    buf.clear();
    let (sec, nsec) = (time_ns / 1_000_000_000, time_ns % 1_000_000_000);
    buf.extend_from_slice(b"{\"transforms\":[");
    for (i, f) in frames.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        buf.extend_from_slice(b"{\"timestamp\":{\"sec\":");
        write_u64(buf, sec);
        buf.extend_from_slice(b",\"nsec\":");
        write_u64(buf, nsec);
        buf.extend_from_slice(b"},\"parent_frame_id\":");
        write_json_string(buf, f.parent);
        buf.extend_from_slice(b",\"child_frame_id\":");
        write_json_string(buf, f.frame);
        for (name, values) in [
            ("translation", &f.translation[..]),
            ("rotation", &f.rotation[..]),
        ] {
            buf.extend_from_slice(b",\"");
            buf.extend_from_slice(name.as_bytes());
            buf.extend_from_slice(b"\":{");
            for (k, &x) in values.iter().enumerate() {
                if k > 0 {
                    buf.push(b',');
                }
                buf.push(b'"');
                buf.extend_from_slice(XYZW[k].as_bytes());
                buf.extend_from_slice(b"\":");
                write_f64(buf, x).map_err(|()| Error::LogNonFinite {
                    topic: TOPIC_TF,
                    field: format!("transforms[{i}].{name}.{}", XYZW[k]),
                    value: x,
                })?;
            }
            buf.push(b'}');
        }
        buf.push(b'}');
    }
    buf.extend_from_slice(b"]}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(x: f64) -> String {
        let mut b = Vec::new();
        write_f64(&mut b, x).unwrap();
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn numbers_are_json() {
        assert_eq!(fmt(1.0), "1.0");
        assert_eq!(fmt(-0.5), "-0.5");
        assert_eq!(fmt(1e-7), "1e-7");
        assert_eq!(fmt(1e300), "1e300");
        assert_eq!(fmt(0.1), "0.1");
        assert!(write_f64(&mut Vec::new(), f64::NAN).is_err());
        assert!(write_f64(&mut Vec::new(), f64::INFINITY).is_err());
    }

    #[test]
    fn strings_are_escaped() {
        let mut b = Vec::new();
        write_json_string(&mut b, "a\"b\\c\n\u{1}é");
        assert_eq!(String::from_utf8(b).unwrap(), "\"a\\\"b\\\\c\\n\\u0001é\"");
    }
}
