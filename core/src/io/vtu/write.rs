//! The `.vtu` writer: points (`Float32`), tetrahedra (`Int64` connectivity
//! and offsets, `UInt8` types) and every point field (`Float32`) as inline
//! base64 binary with a `UInt32` header (`UInt64` when an array exceeds
//! 4 GiB), the active field as `Scalars`. ParaView and VTK read it; the
//! reader reads it back bit for bit.

use crate::io::cells::cell_type;
use crate::io::file::write_atomic;
use crate::mesh::Mesh;
use base64::Engine;
use std::path::Path;

/// Escape an attribute value.
fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// Append one inline binary `DataArray`.
fn data_array(out: &mut String, attrs: &str, data: &[u8], word64: bool) {
    let mut buf = Vec::with_capacity(data.len() + 8);
    if word64 {
        buf.extend_from_slice(&(data.len() as u64).to_le_bytes());
    } else {
        buf.extend_from_slice(&(data.len() as u32).to_le_bytes());
    }
    buf.extend_from_slice(data);
    out.push_str("        <DataArray ");
    out.push_str(attrs);
    out.push_str(" format=\"binary\">\n          ");
    base64::engine::general_purpose::STANDARD.encode_string(&buf, out);
    out.push_str("\n        </DataArray>\n");
}

/// The mesh as a `.vtu` file.
pub fn to_bytes(mesh: &Mesh) -> Vec<u8> {
    let nv = mesh.vertex_count();
    let nt = mesh.tet_count();
    let biggest = [nv.saturating_mul(12), nt.saturating_mul(32)]
        .into_iter()
        .max()
        .unwrap_or(0);
    let word64 = biggest > u32::MAX as usize;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(&format!(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{}\">\n",
        if word64 { "UInt64" } else { "UInt32" }
    ));
    out.push_str("  <UnstructuredGrid>\n");
    out.push_str(&format!(
        "    <Piece NumberOfPoints=\"{nv}\" NumberOfCells=\"{nt}\">\n"
    ));
    match mesh.active_field() {
        Some(f) => out.push_str(&format!(
            "      <PointData Scalars=\"{}\">\n",
            escape_attr(&f.name)
        )),
        None => out.push_str("      <PointData>\n"),
    }
    for f in mesh.fields() {
        let bytes: Vec<u8> = f.values.iter().flat_map(|v| v.to_le_bytes()).collect();
        data_array(
            &mut out,
            &format!("type=\"Float32\" Name=\"{}\"", escape_attr(&f.name)),
            &bytes,
            word64,
        );
    }
    out.push_str("      </PointData>\n      <Points>\n");
    let pts: Vec<u8> = mesh
        .positions()
        .iter()
        .flat_map(|p| p.to_array())
        .flat_map(|v| v.to_le_bytes())
        .collect();
    data_array(
        &mut out,
        "type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\"",
        &pts,
        word64,
    );
    out.push_str("      </Points>\n      <Cells>\n");
    let conn: Vec<u8> = mesh
        .tets()
        .iter()
        .flatten()
        .flat_map(|v| (v.0 as i64).to_le_bytes())
        .collect();
    data_array(
        &mut out,
        "type=\"Int64\" Name=\"connectivity\"",
        &conn,
        word64,
    );
    let offs: Vec<u8> = (1..=nt as u64)
        .flat_map(|i| ((i * 4) as i64).to_le_bytes())
        .collect();
    data_array(&mut out, "type=\"Int64\" Name=\"offsets\"", &offs, word64);
    let types = vec![cell_type::TETRA as u8; nt];
    data_array(&mut out, "type=\"UInt8\" Name=\"types\"", &types, word64);
    out.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out.into_bytes()
}

/// Write the mesh as a `.vtu` file, atomically.
pub fn write(mesh: &Mesh, path: &Path) -> std::io::Result<()> {
    write_atomic(path, &to_bytes(mesh))
}
