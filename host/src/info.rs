//! `tetcast info` and `tetcast convert`.

use crate::cli::{ConvertArgs, InfoArgs};
use crate::load::load_any;
use anyhow::bail;
use tetcast_core::io;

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

pub fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let l = load_any(&args.mesh)?;
    let m = &l.mesh;
    let t = m.topology();
    let r = m.report();
    let (lo, hi) = m.bounds();
    println!("mesh            {}", l.name);
    println!("vertices        {}", thousands(m.vertex_count()));
    println!("tetrahedra      {}", thousands(m.tet_count()));
    println!("faces           {}", thousands(t.face_count()));
    println!("boundary faces  {}", thousands(t.boundary_faces.len()));
    println!("boundary verts  {}", thousands(t.boundary_vertex_count()));
    println!("zero-volume     {}", thousands(r.zero_volume));
    println!(
        "inverted        {} (against the majority orientation)",
        thousands(r.inverted)
    );
    println!("reoriented      {}", thousands(r.reoriented));
    if r.dropped_repeated > 0 {
        println!(
            "dropped         {} (repeated vertex)",
            thousands(r.dropped_repeated)
        );
    }
    if r.dropped_duplicate > 0 {
        println!(
            "dropped         {} (repeated tetrahedron)",
            thousands(r.dropped_duplicate)
        );
    }
    println!(
        "bounds          [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    );
    println!("diagonal        {:.6}", m.diagonal());
    println!("volume          {:.6}", m.volume());
    let active = m.active_field().map(|f| f.name.as_str());
    if m.fields().is_empty() {
        println!("fields          none");
    }
    for f in m.fields() {
        let mark = if Some(f.name.as_str()) == active {
            "*"
        } else {
            " "
        };
        let bad = match f.non_finite() {
            0 => String::new(),
            n => format!(" ({} non-finite)", thousands(n)),
        };
        match f.range() {
            Some((a, b)) => println!("field {mark}        {:<20} [{a:.6e}, {b:.6e}]{bad}", f.name),
            None => println!("field {mark}        {:<20} (no finite values){bad}", f.name),
        }
    }
    println!("load time       {:.1} ms", l.load_time.as_secs_f64() * 1e3);
    Ok(())
}

pub fn convert(args: &ConvertArgs) -> anyhow::Result<()> {
    let l = load_any(&args.mesh)?;
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let bytes = match ext.as_str() {
        "vtu" => io::vtu::to_bytes(&l.mesh),
        "off" => io::off::to_bytes(&l.mesh),
        _ => bail!(
            "{}: unknown output format (use .vtu or .off)",
            args.out.display()
        ),
    };
    crate::output::write_file(&args.out, &bytes)?;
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
