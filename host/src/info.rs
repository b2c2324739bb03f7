//! `tetcast info` and `tetcast convert`: the counts of a mesh ([`Counts`],
//! also what Python's `Mesh.info()` returns) and the writing of a mesh
//! ([`write_mesh`]).

use crate::cli::{ConvertArgs, InfoArgs};
use crate::load::load_any;
use anyhow::bail;
use serde::Serialize;
use std::path::Path;
use tetcast_core::{io, Mesh};

/// Format an integer with thousands separators, as the paper's tables do.
pub fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// One field of a mesh, as `tetcast info` lists it.
#[derive(Clone, Debug, Serialize)]
pub struct FieldInfo {
    /// The field's name.
    pub name: String,
    /// Its finite range, if it has finite values.
    pub range: Option<(f32, f32)>,
    /// Whether it is the active field (marked `*`).
    pub active: bool,
    /// How many of its values are not finite.
    pub non_finite: usize,
}

/// The counts `tetcast info` prints, for one mesh.
#[derive(Clone, Debug, Serialize)]
pub struct Counts {
    pub vertices: usize,
    pub tetrahedra: usize,
    pub faces: usize,
    pub boundary_faces: usize,
    pub boundary_vertices: usize,
    pub zero_volume: usize,
    /// Against the majority orientation.
    pub inverted: usize,
    pub reoriented: usize,
    /// Dropped for repeating a vertex.
    pub dropped: usize,
    /// Dropped for repeating another tetrahedron.
    pub dropped_duplicate: usize,
    /// The bounding box's lowest and highest corners.
    pub bounds: ([f32; 3], [f32; 3]),
    pub diagonal: f32,
    pub volume: f64,
    pub fields: Vec<FieldInfo>,
}

impl Counts {
    /// The counts of `m`.
    pub fn of(m: &Mesh) -> Counts {
        let r = m.report();
        let (lo, hi) = m.bounds();
        let active = m.active_field().map(|f| f.name.as_str());
        Counts {
            vertices: m.vertex_count(),
            tetrahedra: m.tet_count(),
            faces: m.face_count(),
            boundary_faces: m.boundary().len(),
            boundary_vertices: m.boundary_vertex_count(),
            zero_volume: r.zero_volume,
            inverted: r.inverted,
            reoriented: r.reoriented,
            dropped: r.dropped_repeated,
            dropped_duplicate: r.dropped_duplicate,
            bounds: (lo.to_array(), hi.to_array()),
            diagonal: m.diagonal(),
            volume: m.volume(),
            fields: m
                .fields()
                .iter()
                .map(|f| FieldInfo {
                    name: f.name.clone(),
                    range: f.range(),
                    active: Some(f.name.as_str()) == active,
                    non_finite: f.non_finite(),
                })
                .collect(),
        }
    }
}

pub fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let l = load_any(&args.mesh)?;
    let c = Counts::of(&l.mesh);
    println!("mesh            {}", l.name);
    println!("vertices        {}", thousands(c.vertices));
    println!("tetrahedra      {}", thousands(c.tetrahedra));
    println!("faces           {}", thousands(c.faces));
    println!("boundary faces  {}", thousands(c.boundary_faces));
    println!("boundary verts  {}", thousands(c.boundary_vertices));
    println!("zero-volume     {}", thousands(c.zero_volume));
    println!(
        "inverted        {} (against the majority orientation)",
        thousands(c.inverted)
    );
    println!("reoriented      {}", thousands(c.reoriented));
    if c.dropped > 0 {
        println!("dropped         {} (repeated vertex)", thousands(c.dropped));
    }
    if c.dropped_duplicate > 0 {
        println!(
            "dropped         {} (repeated tetrahedron)",
            thousands(c.dropped_duplicate)
        );
    }
    let (lo, hi) = c.bounds;
    println!(
        "bounds          [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    );
    println!("diagonal        {:.6}", c.diagonal);
    println!("volume          {:.6}", c.volume);
    if c.fields.is_empty() {
        println!("fields          none");
    }
    for f in &c.fields {
        let mark = if f.active { "*" } else { " " };
        let bad = match f.non_finite {
            0 => String::new(),
            n => format!(" ({} non-finite)", thousands(n)),
        };
        match f.range {
            Some((a, b)) => println!("field {mark}        {:<20} [{a:.6e}, {b:.6e}]{bad}", f.name),
            None => println!("field {mark}        {:<20} (no finite values){bad}", f.name),
        }
    }
    println!("load time       {:.1} ms", l.load_time.as_secs_f64() * 1e3);
    Ok(())
}

/// Write `mesh` to `out`, choosing the format by extension: `.vtu` (every
/// field) or `.off` (the active field).
pub fn write_mesh(mesh: &Mesh, out: &Path) -> anyhow::Result<()> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let bytes = match ext.as_str() {
        "vtu" => io::vtu::to_bytes(mesh),
        "off" => io::off::to_bytes(mesh),
        _ => bail!(
            "{}: unknown output format (use .vtu or .off)",
            out.display()
        ),
    };
    crate::output::write_file(out, &bytes)
}

pub fn convert(args: &ConvertArgs) -> anyhow::Result<()> {
    let l = load_any(&args.mesh)?;
    write_mesh(&l.mesh, &args.out)?;
    println!(
        "wrote {} ({} vertices, {} tetrahedra)",
        args.out.display(),
        thousands(l.mesh.vertex_count()),
        thousands(l.mesh.tet_count())
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn thousands_groups_digits() {
        assert_eq!(super::thousands(0), "0");
        assert_eq!(super::thousands(999), "999");
        assert_eq!(super::thousands(1000), "1,000");
        assert_eq!(super::thousands(1040588), "1,040,588");
    }
}
