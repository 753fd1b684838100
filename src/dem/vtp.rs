//! VTK XML PolyData (`.vtp`) files: points, vertex or triangle cells, and
//! named point and cell arrays, as ParaView and VTK's own
//! `vtkXMLPolyDataReader` read them.
//!
//! The arrays go into one `<AppendedData encoding="raw">` block after the
//! XML header, not into base64 text inside it: raw bytes are a third
//! smaller than base64, cost nothing to encode, and are what VTK itself
//! writes by default. Every number is written little-endian whatever the
//! host, and the file says so (`byte_order="LittleEndian"`); each array's
//! length header is a `UInt64` (`header_type="UInt64"`), so an array may
//! exceed 4 GiB.
//!
//! With [`Compression::Zlib`] each array is cut into blocks of
//! [`ZLIB_BLOCK`] bytes, each deflated on its own (zlib format), and led
//! by the header `vtkZLibDataCompressor` reads: the number of blocks, the
//! uncompressed block size, the uncompressed size of a partial last block
//! (0 when the last block is full) and each block's compressed size, all
//! `UInt64`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use crate::util::xml::xml_escape;

/// How the arrays' bytes are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    None,
    Zlib,
}

/// Uncompressed bytes per zlib block: VTK's own default block size.
pub const ZLIB_BLOCK: usize = 1 << 15;

/// One named array: its VTK type name, its components per tuple and its
/// little-endian bytes.
#[derive(Clone, Debug)]
pub struct DataArray {
    pub name: String,
    vtk_type: &'static str,
    components: usize,
    /// Bytes per number.
    word: usize,
    bytes: Vec<u8>,
}

impl DataArray {
    /// Scalars (`components` = 1) or tuples of doubles, flattened.
    pub fn float64(name: &str, components: usize, values: impl IntoIterator<Item = f64>) -> Self {
        Self::from_words(name, "Float64", components, values, f64::to_le_bytes)
    }

    /// One 3-vector of doubles per tuple.
    pub fn vectors(name: &str, values: &[[f64; 3]]) -> Self {
        Self::float64(name, 3, values.iter().flatten().copied())
    }

    pub fn uint64(name: &str, values: impl IntoIterator<Item = u64>) -> Self {
        Self::from_words(name, "UInt64", 1, values, u64::to_le_bytes)
    }

    pub fn int64(name: &str, values: impl IntoIterator<Item = i64>) -> Self {
        Self::from_words(name, "Int64", 1, values, i64::to_le_bytes)
    }

    pub fn int32(name: &str, values: impl IntoIterator<Item = i32>) -> Self {
        Self::from_words(name, "Int32", 1, values, i32::to_le_bytes)
    }

    fn from_words<T, const N: usize>(
        name: &str,
        vtk_type: &'static str,
        components: usize,
        values: impl IntoIterator<Item = T>,
        le: fn(T) -> [u8; N],
    ) -> Self {
        let bytes = values.into_iter().flat_map(le).collect();
        DataArray {
            name: name.to_string(),
            vtk_type,
            components,
            word: N,
            bytes,
        }
    }

    /// Tuples held (bytes over the tuple's size).
    pub fn tuples(&self) -> usize {
        self.bytes.len() / (self.word * self.components)
    }
}

/// The cells of a piece.
#[derive(Clone, Debug)]
pub enum Cells {
    /// One vertex cell per point (a grain each), so that ParaView shows the
    /// points with every representation.
    Vertices,
    /// Triangles, as three point indices each.
    Triangles(Vec<[i64; 3]>),
}

/// One PolyData piece.
#[derive(Clone, Debug)]
pub struct PolyData {
    pub points: Vec<[f64; 3]>,
    pub cells: Cells,
    pub point_data: Vec<DataArray>,
    pub cell_data: Vec<DataArray>,
}

impl PolyData {
    fn cell_count(&self) -> usize {
        match &self.cells {
            Cells::Vertices => self.points.len(),
            Cells::Triangles(t) => t.len(),
        }
    }

    /// The whole file.
    pub fn to_bytes(&self, compression: Compression) -> Result<Vec<u8>, String> {
        let n = self.points.len();
        let m = self.cell_count();
        for a in &self.point_data {
            if a.tuples() != n {
                return Err(format!(
                    "point array `{}` holds {} tuples for {n} points",
                    a.name,
                    a.tuples()
                ));
            }
        }
        for a in &self.cell_data {
            if a.tuples() != m {
                return Err(format!(
                    "cell array `{}` holds {} tuples for {m} cells",
                    a.name,
                    a.tuples()
                ));
            }
        }
        let points = DataArray::vectors("Points", &self.points);
        let (connectivity, offsets) = match &self.cells {
            Cells::Vertices => (
                DataArray::int64("connectivity", 0..n as i64),
                DataArray::int64("offsets", 1..=n as i64),
            ),
            Cells::Triangles(t) => (
                DataArray::int64("connectivity", t.iter().flatten().copied()),
                DataArray::int64("offsets", (1..=t.len() as i64).map(|k| 3 * k)),
            ),
        };
        let mut xml = String::new();
        let mut blob: Vec<u8> = Vec::new();
        let mut array = |xml: &mut String, a: &DataArray, named: bool| -> Result<(), String> {
            let name = if named {
                format!(" Name=\"{}\"", xml_escape(&a.name))
            } else {
                String::new()
            };
            let _ = writeln!(
                xml,
                "        <DataArray type=\"{}\"{name} NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>",
                a.vtk_type,
                a.components,
                blob.len()
            );
            encode(&a.bytes, compression, &mut blob)
        };
        let compressor = match compression {
            Compression::None => "",
            Compression::Zlib => " compressor=\"vtkZLibDataCompressor\"",
        };
        let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{compressor}>"
        );
        let _ = writeln!(xml, "  <PolyData>");
        let (verts, polys) = match self.cells {
            Cells::Vertices => (m, 0),
            Cells::Triangles(_) => (0, m),
        };
        let _ = writeln!(
            xml,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{verts}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{polys}\">"
        );
        for (tag, arrays) in [
            ("PointData", &self.point_data),
            ("CellData", &self.cell_data),
        ] {
            let _ = writeln!(xml, "      <{tag}>");
            for a in arrays {
                array(&mut xml, a, true)?;
            }
            let _ = writeln!(xml, "      </{tag}>");
        }
        let _ = writeln!(xml, "      <Points>");
        array(&mut xml, &points, false)?;
        let _ = writeln!(xml, "      </Points>");
        let cells = match self.cells {
            Cells::Vertices => "Verts",
            Cells::Triangles(_) => "Polys",
        };
        let _ = writeln!(xml, "      <{cells}>");
        array(&mut xml, &connectivity, true)?;
        array(&mut xml, &offsets, true)?;
        let _ = writeln!(xml, "      </{cells}>");
        let _ = writeln!(xml, "    </Piece>");
        let _ = writeln!(xml, "  </PolyData>");
        let _ = write!(xml, "  <AppendedData encoding=\"raw\">\n   _");
        let mut out = xml.into_bytes();
        out.extend_from_slice(&blob);
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        Ok(out)
    }

    /// Write the file atomically (a reader never sees half a frame).
    pub fn write(&self, path: &Path, compression: Compression) -> std::io::Result<()> {
        let bytes = self
            .to_bytes(compression)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        crate::util::atomic::write_atomic(path, &bytes)
    }
}

/// One array's bytes as the appended block holds them: a `UInt64` byte
/// count and the bytes, or the zlib header and the deflated blocks.
fn encode(bytes: &[u8], compression: Compression, out: &mut Vec<u8>) -> Result<(), String> {
    match compression {
        Compression::None => {
            out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            out.extend_from_slice(bytes);
        }
        Compression::Zlib => {
            let mut blocks = Vec::new();
            for chunk in bytes.chunks(ZLIB_BLOCK) {
                // Fast deflate: a frame's doubles hardly compress better at
                // higher levels, and a frame is written while the run waits.
                let mut z = flate2::write::ZlibEncoder::new(
                    Vec::with_capacity(chunk.len() / 2),
                    flate2::Compression::fast(),
                );
                z.write_all(chunk).map_err(|e| e.to_string())?;
                blocks.push(z.finish().map_err(|e| e.to_string())?);
            }
            let partial = bytes.len() % ZLIB_BLOCK;
            let header = [blocks.len(), ZLIB_BLOCK, partial]
                .into_iter()
                .chain(blocks.iter().map(Vec::len));
            for word in header {
                out.extend_from_slice(&(word as u64).to_le_bytes());
            }
            for b in &blocks {
                out.extend_from_slice(b);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read as _;

    fn sample() -> PolyData {
        PolyData {
            points: vec![[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
            cells: Cells::Vertices,
            point_data: vec![
                DataArray::float64("radius", 1, [0.5, 0.25]),
                DataArray::uint64("id", [7, 9]),
                DataArray::int32("contacts", [0, 3]),
            ],
            cell_data: vec![],
        }
    }

    /// The XML part, and the appended bytes after the `_`.
    fn split(file: &[u8]) -> (String, Vec<u8>) {
        let marker = b"encoding=\"raw\">\n   _";
        let at = file
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("the appended block");
        let head = String::from_utf8(file[..at + marker.len()].to_vec()).unwrap();
        let tail = b"\n  </AppendedData>\n</VTKFile>\n";
        assert!(file.ends_with(tail));
        (
            head,
            file[at + marker.len()..file.len() - tail.len()].to_vec(),
        )
    }

    fn offsets(head: &str) -> Vec<usize> {
        head.split("offset=\"")
            .skip(1)
            .map(|s| s.split('"').next().unwrap().parse().unwrap())
            .collect()
    }

    fn word(b: &[u8], k: usize) -> usize {
        u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().unwrap()) as usize
    }

    #[test]
    fn raw_arrays_sit_at_their_offsets_with_their_byte_counts() {
        let file = sample().to_bytes(Compression::None).unwrap();
        let (head, blob) = split(&file);
        assert!(head.contains("header_type=\"UInt64\"") && !head.contains("compressor"));
        assert!(head.contains("NumberOfPoints=\"2\" NumberOfVerts=\"2\""));
        let off = offsets(&head);
        // radius, id, contacts, points, connectivity, offsets.
        assert_eq!(off.len(), 6);
        let sizes = [16, 16, 8, 48, 16, 16];
        for (k, (&o, &s)) in off.iter().zip(&sizes).enumerate() {
            assert_eq!(word(&blob[o..], 0), s, "array {k}");
        }
        assert_eq!(*off.last().unwrap() + 8 + 16, blob.len());
        // The second point's z, bit for bit.
        let p = off[3] + 8 + 5 * 8;
        assert_eq!(f64::from_le_bytes(blob[p..p + 8].try_into().unwrap()), 5.0);
        // Vertex offsets end each one-point cell.
        let o = off[5] + 8;
        assert_eq!(word(&blob[o..], 1), 2);
    }

    #[test]
    fn zlib_blocks_inflate_to_the_array_and_the_header_counts_them() {
        // 5000 doubles: 40 000 bytes, one full block and a partial one.
        let big: Vec<f64> = (0..5000).map(|i| i as f64 * 0.5).collect();
        let pd = PolyData {
            points: vec![[0.0; 3]; 5000],
            cells: Cells::Vertices,
            point_data: vec![DataArray::float64("r", 1, big.clone())],
            cell_data: vec![],
        };
        let file = pd.to_bytes(Compression::Zlib).unwrap();
        let (head, blob) = split(&file);
        assert!(head.contains("compressor=\"vtkZLibDataCompressor\""));
        let o = offsets(&head)[0];
        let b = &blob[o..];
        assert_eq!(word(b, 0), 2, "blocks");
        assert_eq!(word(b, 1), ZLIB_BLOCK);
        assert_eq!(word(b, 2), 40_000 - ZLIB_BLOCK, "partial last block");
        let (c0, c1) = (word(b, 3), word(b, 4));
        let data = &b[5 * 8..];
        let mut out = Vec::new();
        for block in [&data[..c0], &data[c0..c0 + c1]] {
            flate2::read::ZlibDecoder::new(block)
                .read_to_end(&mut out)
                .unwrap();
        }
        let back: Vec<f64> = out
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, big);
        // The next array starts right after this one.
        assert_eq!(offsets(&head)[1], o + 5 * 8 + c0 + c1);
    }

    #[test]
    fn a_full_last_block_is_not_partial() {
        let mut out = Vec::new();
        encode(&vec![1u8; 2 * ZLIB_BLOCK], Compression::Zlib, &mut out).unwrap();
        assert_eq!((word(&out, 0), word(&out, 2)), (2, 0));
    }

    #[test]
    fn arrays_of_the_wrong_length_are_refused() {
        let mut pd = sample();
        pd.point_data.push(DataArray::float64("short", 1, [1.0]));
        let e = pd.to_bytes(Compression::None).unwrap_err();
        assert!(e.contains("`short` holds 1 tuples for 2 points"), "{e}");
    }

    #[test]
    fn triangles_and_cell_data() {
        let pd = PolyData {
            points: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            cells: Cells::Triangles(vec![[0, 1, 2]]),
            point_data: vec![],
            cell_data: vec![DataArray::int32("wall", [4])],
        };
        let file = pd.to_bytes(Compression::None).unwrap();
        let (head, _) = split(&file);
        assert!(head.contains("NumberOfVerts=\"0\"") && head.contains("NumberOfPolys=\"1\""));
        assert!(head.contains("<Polys>") && head.contains("Name=\"wall\""));
    }
}
