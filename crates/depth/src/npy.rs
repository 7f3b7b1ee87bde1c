//! numpy's `.npy` array format (one member of an npz), parsed by hand: the header is checked
//! against the bytes that follow it before anything is allocated for the array, so a header
//! that claims a 100000×100000 array in a 1 KB file is refused instead of aborting the
//! process. Floating-point arrays of 2, 4 or 8 bytes, either byte order and either memory
//! order are read; anything else is refused with what the header says.

use ndarray::{Array2, ShapeBuilder};

/// numpy's default `max_header_size`: a longer header is not one numpy would read.
pub(crate) const MAX_HEADER: usize = 10_000;

/// A depth array as the file stores it. float16 is widened to float32 exactly; float64 is
/// kept, because the depth matrix rounds the float64 value itself, as the reference does.
#[derive(Debug, Clone, PartialEq)]
pub enum DepthArray {
    /// float32 (or float16, widened).
    F32(Array2<f32>),
    /// float64.
    F64(Array2<f64>),
}

impl DepthArray {
    /// `(height, width)`.
    pub fn dim(&self) -> (usize, usize) {
        match self {
            DepthArray::F32(a) => a.dim(),
            DepthArray::F64(a) => a.dim(),
        }
    }

    /// The values as float32 (float64 rounded to nearest, as numpy's `astype('f4')`), for
    /// everything but the matrix: maps, scores, resizing.
    pub fn into_f32(self) -> Array2<f32> {
        match self {
            DepthArray::F32(a) => a,
            DepthArray::F64(a) => a.mapv(|v| v as f32),
        }
    }
}

/// Element types numpy may write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Float {
    /// `f2`.
    F16,
    /// `f4`.
    F32,
    /// `f8`.
    F64,
}

impl Float {
    fn size(self) -> usize {
        match self {
            Float::F16 => 2,
            Float::F32 => 4,
            Float::F64 => 8,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Float::F16 => "float16",
            Float::F32 => "float32",
            Float::F64 => "float64",
        }
    }
}

/// What an `.npy` header says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The element type, when it is a float this reader takes.
    pub float: Option<Float>,
    /// `descr` as written, e.g. `<f4`.
    pub descr: String,
    /// `>`: most significant byte first.
    pub big_endian: bool,
    /// Column-major data.
    pub fortran_order: bool,
    /// The dimensions.
    pub shape: Vec<u64>,
    /// Bytes before the data: magic, version, length field and the header text.
    pub(crate) data_offset: usize,
}

impl Header {
    /// `float32 ('<f4')`, or the descr alone for types this reader does not take.
    pub(crate) fn dtype_text(&self) -> String {
        match self.float {
            Some(f) => format!("{} ('{}')", f.name(), self.descr),
            None => match numpy_name(&self.descr) {
                Some(n) => format!("{n} ('{}')", self.descr),
                None => format!("'{}'", self.descr),
            },
        }
    }

    /// `360×640`, `0×0`, `1×360×640`, or `a scalar`.
    pub(crate) fn shape_text(&self) -> String {
        if self.shape.is_empty() {
            return "a scalar".into();
        }
        self.shape
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join("×")
    }
}

/// numpy's name for a simple descr such as `<i4` (`int32`), to say what a file holds.
fn numpy_name(descr: &str) -> Option<String> {
    let t = descr.trim_start_matches(['<', '>', '=', '|']);
    let (kind, bytes) = t.split_at(t.len().min(1));
    let bits = bytes.parse::<u32>().ok()?.checked_mul(8)?;
    let kind = match kind {
        "i" => "int",
        "u" => "uint",
        "f" => "float",
        "c" => "complex",
        "b" if bits == 8 => return Some("bool".into()),
        _ => return None,
    };
    Some(format!("{kind}{bits}"))
}

/// Bytes to read before [`parse_header`] can know the header's length.
pub const PREAMBLE: usize = 12;

/// The total header length (`data_offset`) from the first [`PREAMBLE`] bytes (fewer when the
/// entry is that short).
pub fn header_len(pre: &[u8]) -> Result<usize, String> {
    if pre.len() < 10 || &pre[..6] != b"\x93NUMPY" {
        return Err(
            "is not a .npy array (no \\x93NUMPY magic): write it with numpy.savez(f, depth=array)"
                .into(),
        );
    }
    let (fixed, len) = match pre[6] {
        1 => (10, u16::from_le_bytes([pre[8], pre[9]]) as usize),
        2 | 3 if pre.len() >= 12 => (
            12,
            u32::from_le_bytes([pre[8], pre[9], pre[10], pre[11]]) as usize,
        ),
        v => {
            return Err(format!(
                "is .npy format version {v}, which numpy never wrote (1, 2 and 3 exist): write it again with numpy.savez"
            ));
        }
    };
    if len > MAX_HEADER {
        return Err(format!(
            "has a {len}-byte .npy header, over numpy's {MAX_HEADER}-byte limit: the file is damaged; write it again with numpy.savez"
        ));
    }
    Ok(fixed + len)
}

/// Parses the whole header (`bytes` holds at least [`header_len`] bytes).
pub fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    let data_offset = header_len(bytes)?;
    let start = if bytes[6] == 1 { 10 } else { 12 };
    let text = bytes
        .get(start..data_offset)
        .ok_or("ends inside its .npy header: the file is truncated; write it again")?;
    // v1/v2 are latin-1, v3 UTF-8; the keys and values numpy writes are ASCII either way.
    let text: String = text.iter().map(|&b| b as char).collect();
    let bad = |why: &str| {
        format!(
            "has a .npy header that cannot be read ({why}): {text:?}; write it again with numpy.savez"
        )
    };
    let dict = match Lit::parse(&text).map_err(|e| bad(&e))? {
        Lit::Dict(d) => d,
        _ => return Err(bad("not a dictionary")),
    };
    let get = |k: &str| dict.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let descr = match get("descr") {
        Some(Lit::Str(s)) => s.clone(),
        Some(_) => {
            return Err(
                "holds a structured array (its descr is a list of fields), not plain depth values: save one float field, e.g. numpy.savez(f, depth=a['depth'])".into(),
            );
        }
        None => return Err(bad("no 'descr'")),
    };
    let fortran_order = match get("fortran_order") {
        Some(Lit::Bool(b)) => *b,
        _ => return Err(bad("no 'fortran_order' True/False")),
    };
    let shape = match get("shape") {
        Some(Lit::Tuple(items)) => items
            .iter()
            .map(|v| match v {
                Lit::Int(n) => Ok(*n),
                _ => Err(bad("'shape' is not a tuple of integers")),
            })
            .collect::<Result<Vec<u64>, String>>()?,
        _ => return Err(bad("no 'shape' tuple")),
    };
    let (order, kind) = descr.split_at(descr.len().min(1));
    let big_endian = order == ">";
    let float = match (order, kind) {
        ("<" | ">" | "=", "f2") => Some(Float::F16),
        ("<" | ">" | "=", "f4") => Some(Float::F32),
        ("<" | ">" | "=", "f8") => Some(Float::F64),
        _ => None,
    };
    Ok(Header {
        float,
        descr,
        big_endian,
        fortran_order,
        shape,
        data_offset,
    })
}

/// Checks that the header describes a non-empty 2-D float array whose data is exactly
/// `data_len` bytes and at most `limit` bytes, and returns `(height, width, type)`.
pub fn check(h: &Header, data_len: u64, limit: u64) -> Result<(usize, usize, Float), String> {
    let found = || format!("{} {} array", h.shape_text(), h.dtype_text());
    let Some(float) = h.float else {
        return Err(format!(
            "holds a {}, not floating-point depth: store float16, float32 or float64, e.g. numpy.savez(f, depth=a.astype('float32'))",
            found()
        ));
    };
    let [height, width] = h.shape[..] else {
        return Err(format!(
            "holds a {}, not a 2-D H×W depth array: save the 2-D frame, e.g. numpy.savez(f, depth=a.squeeze())",
            found()
        ));
    };
    if height == 0 || width == 0 {
        return Err(format!(
            "holds an empty {}: a depth frame needs at least one value; write the frame's depth again",
            found()
        ));
    }
    let want = height
        .checked_mul(width)
        .and_then(|n| n.checked_mul(float.size() as u64));
    if want != Some(data_len) {
        let want = want.map_or_else(|| "more than 2^64".into(), |n| n.to_string());
        return Err(format!(
            "has a header that claims a {} ({want} bytes) but {data_len} bytes of data follow it: the file is damaged or truncated; write it again with numpy.savez",
            found()
        ));
    }
    if data_len > limit {
        return Err(format!(
            "holds a {} of {} MiB, over the {} MiB limit for a depth array: store the frame at 360×640",
            found(),
            data_len.div_ceil(1 << 20),
            limit >> 20
        ));
    }
    // Both fit in memory (checked above against the limit), so they fit in usize.
    Ok((height as usize, width as usize, float))
}

/// Decodes the data of a checked header (`data.len()` = height × width × item size).
pub fn decode(h: &Header, height: usize, width: usize, float: Float, data: &[u8]) -> DepthArray {
    let be = h.big_endian;
    let shape = (height, width).set_f(h.fortran_order);
    fn standard<T: Clone>(a: Array2<T>) -> Array2<T> {
        if a.is_standard_layout() {
            a
        } else {
            a.as_standard_layout().into_owned()
        }
    }
    match float {
        Float::F64 => {
            let v = data
                .chunks_exact(8)
                .map(|c| {
                    let b: [u8; 8] = c.try_into().expect("8-byte chunk");
                    if be {
                        f64::from_be_bytes(b)
                    } else {
                        f64::from_le_bytes(b)
                    }
                })
                .collect();
            DepthArray::F64(standard(
                Array2::from_shape_vec(shape, v).expect("length checked against the shape"),
            ))
        }
        Float::F32 | Float::F16 => {
            let v = data
                .chunks_exact(float.size())
                .map(|c| match (float, be) {
                    (Float::F16, false) => f16_to_f32(u16::from_le_bytes([c[0], c[1]])),
                    (Float::F16, true) => f16_to_f32(u16::from_be_bytes([c[0], c[1]])),
                    (_, false) => f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                    (_, true) => f32::from_be_bytes([c[0], c[1], c[2], c[3]]),
                })
                .collect();
            DepthArray::F32(standard(
                Array2::from_shape_vec(shape, v).expect("length checked against the shape"),
            ))
        }
    }
}

/// IEEE half to single precision; exact (every half value is a float32 value).
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = u32::from(h >> 15) << 31;
    let exp = u32::from((h >> 10) & 0x1f);
    let mant = u32::from(h & 0x3ff);
    match exp {
        // Zero and subnormals: mant · 2⁻²⁴, exact in float32.
        0 => {
            let v = mant as f32 * (1.0 / 16_777_216.0);
            if sign != 0 { -v } else { v }
        }
        // Infinities and NaN (payload kept).
        31 => f32::from_bits(sign | 0x7f80_0000 | (mant << 13)),
        _ => f32::from_bits(sign | ((exp + 112) << 23) | (mant << 13)),
    }
}

/// The Python literals a `.npy` header uses.
#[derive(Debug, Clone, PartialEq)]
enum Lit {
    Str(String),
    Bool(bool),
    Int(u64),
    Tuple(Vec<Lit>),
    List(Vec<Lit>),
    Dict(Vec<(String, Lit)>),
    None,
}

impl Lit {
    fn parse(text: &str) -> Result<Lit, String> {
        let mut p = Parser {
            s: text.as_bytes(),
            i: 0,
            depth: 0,
        };
        let v = p.value()?;
        p.ws();
        if p.i != p.s.len() {
            return Err(format!("unexpected text at byte {}", p.i));
        }
        Ok(v)
    }
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    depth: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.s.get(self.i).is_some_and(u8::is_ascii_whitespace) {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }

    fn value(&mut self) -> Result<Lit, String> {
        // The header is at most MAX_HEADER bytes; nesting is bounded anyway.
        if self.depth > 16 {
            return Err("nested too deeply".into());
        }
        match self.peek() {
            Some(q @ (b'\'' | b'"')) => self.string(q).map(Lit::Str),
            Some(b'{') => {
                self.depth += 1;
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    if self.peek() == Some(b'}') {
                        self.i += 1;
                        break;
                    }
                    let key = match self.value()? {
                        Lit::Str(k) => k,
                        _ => return Err("a key is not a string".into()),
                    };
                    if self.peek() != Some(b':') {
                        return Err("expected ':'".into());
                    }
                    self.i += 1;
                    items.push((key, self.value()?));
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {}
                        _ => return Err("expected ',' or '}'".into()),
                    }
                }
                self.depth -= 1;
                Ok(Lit::Dict(items))
            }
            Some(open @ (b'(' | b'[')) => {
                let close = if open == b'(' { b')' } else { b']' };
                self.depth += 1;
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    if self.peek() == Some(close) {
                        self.i += 1;
                        break;
                    }
                    items.push(self.value()?);
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(c) if c == close => {}
                        _ => return Err("expected ',' or a closing bracket".into()),
                    }
                }
                self.depth -= 1;
                Ok(if open == b'(' {
                    Lit::Tuple(items)
                } else {
                    Lit::List(items)
                })
            }
            Some(c) if c.is_ascii_digit() => {
                let start = self.i;
                while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                    self.i += 1;
                }
                // Python 2 wrote `360L`.
                if self.s.get(self.i) == Some(&b'L') {
                    self.i += 1;
                }
                let digits = std::str::from_utf8(&self.s[start..self.i])
                    .expect("ASCII digits")
                    .trim_end_matches('L');
                digits
                    .parse()
                    .map(Lit::Int)
                    .map_err(|_| format!("the number {digits} is too large"))
            }
            Some(_) => {
                for (word, lit) in [
                    ("True", Lit::Bool(true)),
                    ("False", Lit::Bool(false)),
                    ("None", Lit::None),
                ] {
                    if self.s[self.i..].starts_with(word.as_bytes()) {
                        self.i += word.len();
                        return Ok(lit);
                    }
                }
                Err(format!("unexpected text at byte {}", self.i))
            }
            None => Err("it ends early".into()),
        }
    }

    fn string(&mut self, quote: u8) -> Result<String, String> {
        self.i += 1;
        let start = self.i;
        while let Some(&c) = self.s.get(self.i) {
            if c == quote {
                let s = self.s[start..self.i].iter().map(|&b| b as char).collect();
                self.i += 1;
                return Ok(s);
            }
            if c == b'\\' {
                return Err("escapes in a string".into());
            }
            self.i += 1;
        }
        Err("a string is not closed".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
        let mut text = format!(
            "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
            if fortran { "True" } else { "False" }
        );
        while (10 + text.len() + 1) % 64 != 0 {
            text.push(' ');
        }
        text.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((text.len() as u16).to_le_bytes());
        out.extend(text.as_bytes());
        out.extend(data);
        out
    }

    fn read(bytes: &[u8]) -> Result<DepthArray, String> {
        let h = parse_header(bytes)?;
        let data = &bytes[h.data_offset..];
        let (height, width, float) = check(&h, data.len() as u64, 1 << 29)?;
        Ok(decode(&h, height, width, float, data))
    }

    #[test]
    fn reads_every_float_layout() {
        let le: Vec<u8> = [1.5f32, 2.0, 3.25, -4.0, 5.0, 6.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let want = Array2::from_shape_vec((2, 3), vec![1.5f32, 2.0, 3.25, -4.0, 5.0, 6.0]).unwrap();
        assert_eq!(
            read(&npy("<f4", false, "(2, 3)", &le)).unwrap(),
            DepthArray::F32(want.clone())
        );
        let be: Vec<u8> = want.iter().flat_map(|v| v.to_be_bytes()).collect();
        assert_eq!(
            read(&npy(">f4", false, "(2, 3)", &be)).unwrap(),
            DepthArray::F32(want.clone())
        );
        // Fortran order: columns one after another.
        let cols: Vec<u8> = want.t().iter().flat_map(|v| v.to_le_bytes()).collect();
        let DepthArray::F32(f) = read(&npy("<f4", true, "(2, 3)", &cols)).unwrap() else {
            panic!("float32")
        };
        assert_eq!(f, want);
        assert!(f.is_standard_layout());
        let f8: Vec<u8> = [0.125000001f64, 2.0]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        assert_eq!(
            read(&npy(">f8", false, "(1, 2)", &f8)).unwrap(),
            DepthArray::F64(Array2::from_shape_vec((1, 2), vec![0.125000001, 2.0]).unwrap())
        );
        // float16 1.5, -2, 65504 (max), 2⁻²⁴ (smallest subnormal), inf.
        let f2: Vec<u8> = [0x3e00u16, 0xc000, 0x7bff, 0x0001, 0x7c00]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(
            read(&npy("<f2", false, "(1, 5)", &f2)).unwrap(),
            DepthArray::F32(
                Array2::from_shape_vec(
                    (1, 5),
                    vec![1.5, -2.0, 65504.0, 5.960_464_5e-8, f32::INFINITY]
                )
                .unwrap()
            )
        );
    }

    #[test]
    fn refuses_headers_that_do_not_match_their_data() {
        let e = read(&npy("<f4", false, "(100000, 100000)", &[0; 16])).unwrap_err();
        assert!(
            e.contains("claims a 100000×100000 float32 ('<f4') array (40000000000 bytes)")
                && e.contains("16 bytes"),
            "{e}"
        );
        let e = read(&npy("<f4", false, "(0, 0)", &[])).unwrap_err();
        assert!(e.contains("empty 0×0"), "{e}");
        let e = read(&npy("<f4", false, "(1, 360, 640)", &[])).unwrap_err();
        assert!(e.contains("1×360×640") && e.contains("2-D"), "{e}");
        let e = read(&npy("<i4", false, "(1, 1)", &[0; 4])).unwrap_err();
        assert!(e.contains("int32 ('<i4')") && e.contains("float32"), "{e}");
        let e = read(&npy("<f8", false, "(4294967296, 4294967296)", &[0; 8])).unwrap_err();
        assert!(e.contains("more than 2^64"), "{e}");
        let e = read(&npy("<f4", false, "(99999999999999999999999, 1)", &[])).unwrap_err();
        assert!(e.contains("too large"), "{e}");
        assert!(
            read(b"\x93NUMPY\x07\x00\x00\x00")
                .unwrap_err()
                .contains("version 7")
        );
        assert!(read(b"PK\x03\x04 not npy").unwrap_err().contains("magic"));
        let mut long = b"\x93NUMPY\x02\x00".to_vec();
        long.extend(u32::MAX.to_le_bytes());
        assert!(read(&long).unwrap_err().contains("limit"));
    }
}
