//! `tetcast gen`: write a deterministic warped structured grid
//! ([`tetcast_core::synthetic`]) for scale benchmarks, as PLOT3D (XYZ and
//! Q, written straight from the grid's formulas) or `.vtu` (through a mesh
//! in memory, so capped lower).

use crate::args::check_parent;
use crate::cli::{GenArgs, GenFormat};
use anyhow::{bail, Context};
use tetcast_core::io::{plot3d, vtu};
use tetcast_core::synthetic::{self, WarpedGrid};

/// The most tetrahedra `--format vtu` writes: the mesh is built in memory.
pub const MAX_VTU_CELLS: usize = 20_000_000;

/// Run `tetcast gen`.
pub fn run(a: &GenArgs) -> anyhow::Result<()> {
    let grid = match (&a.cells, &a.dims) {
        (Some(c), _) => WarpedGrid::with_cells(parse_count(c)?)?,
        (None, Some(d)) => WarpedGrid::new(parse_dims(d)?)?,
        (None, None) => bail!("give --cells N or --dims NIxNJxNK"),
    };
    check_parent(&a.out)?;
    let [ni, nj, nk] = grid.dims();
    match a.format {
        GenFormat::Plot3d => {
            let Some(q) = plot3d::q_candidates(&a.out).into_iter().next() else {
                bail!(
                    "{}: a PLOT3D XYZ file name needs `xyz` in it or the extension .x or .xyz, \
                     so that its Q file can be found beside it",
                    a.out.display()
                );
            };
            grid.write_plot3d(&a.out, &q)
                .with_context(|| format!("writing {} and {}", a.out.display(), q.display()))?;
            println!(
                "{}, {}: {ni}x{nj}x{nk} points, {} tetrahedra",
                a.out.display(),
                q.display(),
                grid.cells()
            );
        }
        GenFormat::Vtu => {
            if grid.cells() > MAX_VTU_CELLS {
                bail!(
                    "{} tetrahedra: --format vtu writes at most {MAX_VTU_CELLS} (the mesh is built \
                     in memory); use --format plot3d",
                    grid.cells()
                );
            }
            let mesh = grid.mesh()?;
            vtu::write(&mesh, &a.out).with_context(|| format!("writing {}", a.out.display()))?;
            println!(
                "{}: {ni}x{nj}x{nk} points, {} tetrahedra",
                a.out.display(),
                mesh.tet_count()
            );
        }
    }
    Ok(())
}

/// `--cells`: a count like `8640000`, `500k` or `8.64M`.
fn parse_count(s: &str) -> anyhow::Result<u64> {
    synthetic::parse_count(s).with_context(|| {
        format!("--cells {s:?}: expected a positive count like 8640000, 500k or 8.64M")
    })
}

/// Dimensions `NIxNJxNK`.
fn parse_dims(s: &str) -> anyhow::Result<[usize; 3]> {
    let v: Vec<usize> = s
        .split('x')
        .map(|x| x.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--dims {s:?}: expected NIxNJxNK, like 121x121x121"))?;
    match v[..] {
        [a, b, c] => Ok([a, b, c]),
        _ => bail!("--dims {s:?}: expected three numbers NIxNJxNK"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_dims_parse() {
        assert_eq!(parse_count("8.64M").unwrap(), 8_640_000);
        assert!(parse_count("lots").is_err());
        assert_eq!(parse_dims("3x4x5").unwrap(), [3, 4, 5]);
        assert!(parse_dims("3x4").is_err());
        assert!(parse_dims("3xax5").is_err());
    }
}
