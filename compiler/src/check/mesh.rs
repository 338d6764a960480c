//! Reading triangle meshes for mesh obstacles: STL (binary and ASCII) and Wavefront OBJ.
//!
//! Formats: binary STL is an 80-byte header, a little-endian `u32` triangle count and 50 bytes per
//! triangle (normal, three vertices as `f32` triples, a 2-byte attribute); ASCII STL is
//! `solid … facet … vertex x y z … endsolid`; OBJ uses `v x y z` and `f i j k …` lines (1-based or
//! negative indices, `i/t/n` forms, polygons fanned into triangles). Vertices are deduplicated bit for
//! bit so the result is an indexed mesh. Parsing is total: malformed input is an error, never a panic.

use std::collections::HashMap;

/// An indexed triangle mesh in the file's units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshData {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Parses `bytes` as STL or OBJ, choosing by the extension of `path` (`.obj` is OBJ, anything else STL).
pub fn parse(path: &str, bytes: &[u8]) -> Result<MeshData, String> {
    let mesh =
        if path.to_ascii_lowercase().ends_with(".obj") { parse_obj(bytes)? } else { parse_stl(bytes)? };
    if mesh.triangles.is_empty() {
        return Err("it has no triangles".to_string());
    }
    without_degenerate_triangles(mesh)
}

/// The mesh without its zero-area triangles (slivers whose corners are collinear or coincide, to
/// rounding: `|(b − a) × (c − a)| ≤ 10⁻¹²·|b − a|·|c − a|`), which bound no volume and would only
/// confuse the collision queries; an error when no triangle is left.
fn without_degenerate_triangles(mesh: MeshData) -> Result<MeshData, String> {
    let at = |i: u32| mesh.vertices.get(i as usize).copied().unwrap_or([f64::NAN; 3]);
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut b = Builder::default();
    for tri in &mesh.triangles {
        let [a, p, q] = tri.map(at);
        let (u, v) = (sub(p, a), sub(q, a));
        let cross = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        // A NaN (an index out of range) fails the comparison too.
        let has_area = norm(cross) > 1e-12 * norm(u) * norm(v);
        if !has_area {
            continue;
        }
        let corners = [b.vertex(a)?, b.vertex(p)?, b.vertex(q)?];
        b.mesh.triangles.push(corners);
    }
    if b.mesh.triangles.is_empty() {
        return Err(format!(
            "all of its {} triangles have zero area (their corners are collinear)",
            mesh.triangles.len()
        ));
    }
    Ok(b.mesh)
}

#[derive(Default)]
struct Builder {
    mesh: MeshData,
    index: HashMap<[u64; 3], u32>,
}

impl Builder {
    fn vertex(&mut self, v: [f64; 3]) -> Result<u32, String> {
        if v.iter().any(|x| !x.is_finite()) {
            return Err("a vertex coordinate is not finite".to_string());
        }
        let key = [v[0].to_bits(), v[1].to_bits(), v[2].to_bits()];
        if let Some(i) = self.index.get(&key) {
            return Ok(*i);
        }
        let i = u32::try_from(self.mesh.vertices.len()).map_err(|_| "too many vertices".to_string())?;
        self.mesh.vertices.push(v);
        self.index.insert(key, i);
        Ok(i)
    }
}

fn parse_stl(bytes: &[u8]) -> Result<MeshData, String> {
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if count.checked_mul(50).and_then(|n| n.checked_add(84)) == Some(bytes.len()) {
            return parse_binary_stl(&bytes[84..], count);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| "it is neither binary STL nor text".to_string())?;
    if !text.trim_start().starts_with("solid") {
        return Err(
            "it is neither binary STL (size does not match its triangle count) nor ASCII STL".to_string()
        );
    }
    parse_ascii_stl(text)
}

fn parse_binary_stl(body: &[u8], count: usize) -> Result<MeshData, String> {
    let mut b = Builder::default();
    for t in 0..count {
        let rec = body.get(t * 50..t * 50 + 50).ok_or("truncated triangle record")?;
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let mut v = [0.0f64; 3];
            for (c, out) in v.iter_mut().enumerate() {
                let at = 12 + k * 12 + c * 4;
                let raw = rec.get(at..at + 4).ok_or("truncated vertex")?;
                *out = f64::from(f32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]));
            }
            *slot = b.vertex(v)?;
        }
        b.mesh.triangles.push(tri);
    }
    Ok(b.mesh)
}

fn parse_ascii_stl(text: &str) -> Result<MeshData, String> {
    let mut b = Builder::default();
    let mut pending: Vec<u32> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vertex") => {
                let v = three_numbers(&mut words).ok_or_else(|| format!("line {}: bad vertex", n + 1))?;
                pending.push(b.vertex(v).map_err(|e| format!("line {}: {e}", n + 1))?);
            }
            Some("endloop") => {
                if pending.len() < 3 {
                    return Err(format!("line {}: a facet has fewer than 3 vertices", n + 1));
                }
                for k in 1..pending.len() - 1 {
                    b.mesh.triangles.push([pending[0], pending[k], pending[k + 1]]);
                }
                pending.clear();
            }
            _ => {}
        }
    }
    Ok(b.mesh)
}

fn three_numbers<'a>(words: &mut impl Iterator<Item = &'a str>) -> Option<[f64; 3]> {
    let x = words.next()?.parse().ok()?;
    let y = words.next()?.parse().ok()?;
    let z = words.next()?.parse().ok()?;
    Some([x, y, z])
}

fn parse_obj(bytes: &[u8]) -> Result<MeshData, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "an OBJ file must be text".to_string())?;
    let mut b = Builder::default();
    let mut positions: Vec<u32> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let v = three_numbers(&mut words).ok_or_else(|| format!("line {}: bad vertex", n + 1))?;
                positions.push(b.vertex(v).map_err(|e| format!("line {}: {e}", n + 1))?);
            }
            Some("f") => {
                let mut face = Vec::new();
                for w in words {
                    let first = w.split('/').next().unwrap_or("");
                    let i: i64 =
                        first.parse().map_err(|_| format!("line {}: bad face index `{w}`", n + 1))?;
                    let idx = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        positions.len() as i64 + i
                    } else {
                        return Err(format!("line {}: face index 0 (OBJ indices start at 1)", n + 1));
                    };
                    let v = usize::try_from(idx)
                        .ok()
                        .and_then(|k| positions.get(k))
                        .ok_or_else(|| format!("line {}: face refers to missing vertex {i}", n + 1))?;
                    face.push(*v);
                }
                if face.len() < 3 {
                    return Err(format!("line {}: a face has fewer than 3 vertices", n + 1));
                }
                for k in 1..face.len() - 1 {
                    b.mesh.triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(b.mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut out = vec![0u8; 80];
        out.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            out.extend([0u8; 12]);
            for v in t {
                for c in v {
                    out.extend(c.to_le_bytes());
                }
            }
            out.extend([0u8; 2]);
        }
        out
    }

    #[test]
    fn binary_stl_is_indexed() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 0.0, 0.0];
        let c = [0.0, 1.0, 0.0];
        let d = [0.0, 0.0, 1.0];
        let m = parse("x.stl", &binary_stl(&[[a, b, c], [a, b, d]])).unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 1, 3]]);
    }

    #[test]
    fn ascii_stl_and_obj() {
        let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert_eq!(parse("t.STL", stl.as_bytes()).unwrap().triangles.len(), 1);
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 -1\n";
        let m = parse("q.obj", obj.as_bytes()).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn malformed_meshes_are_errors() {
        assert!(parse("x.stl", b"garbage").is_err());
        assert!(parse("x.obj", b"v 0 0 0\nf 1 2 3\n").unwrap_err().contains("missing vertex"));
        assert!(parse("x.obj", b"v 0 0\n").is_err());
        assert!(parse("x.obj", b"v 0 0 0\n").unwrap_err().contains("no triangles"));
        assert!(parse("x.stl", &[0u8; 84]).unwrap_err().contains("no triangles"));
        // Slivers bound nothing: a mesh of them is not usable, and they are dropped from one that has
        // real triangles too.
        let sliver = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
        assert!(parse("line.obj", sliver.as_bytes()).unwrap_err().contains("zero area"));
        let mixed = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n";
        let m = parse("mixed.obj", mixed.as_bytes()).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.vertices, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    }
}
