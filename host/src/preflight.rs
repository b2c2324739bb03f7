//! Checks of a whole command line before any work: the files it reads and
//! writes, and options that mean nothing for the input given.
//!
//! * An output never replaces an input of the same command (the mesh, its
//!   Q file, a camera, transfer function, path, report, error table or
//!   pyramid file), and two outputs never share a file. Paths are compared
//!   as [`crate::output::resolve`] makes them (symbolic links followed,
//!   also to files that do not exist yet, the folder canonical), and
//!   existing files also by device and inode, which catches hard links.
//!   Character devices (`/dev/null`) may take several outputs.
//! * `--q` names the Q file of a PLOT3D mesh; given with a mesh read by
//!   another reader (by its extension, as `tetcast_core::io::load` picks
//!   them), it would be ignored, so it is refused.
//!
//! Folders of outputs (`replay --frames-out`, `tradeoff --out`) are
//! claimed by the names written into them.

use crate::cli::{Command, ErrorsArg, GenFormat, LodCommand, MeshArgs};
use crate::output::{is_char_device, resolve};
use anyhow::bail;
use std::path::{Path, PathBuf};
use tetcast_core::io::plot3d::q_candidates;

/// The generated path kinds `replay --path` takes instead of a file.
const PATH_KINDS: [&str; 5] = ["orbit", "zoom", "stop-and-go", "stopandgo", "stop_and_go"];

/// The files `tetcast tradeoff --out DIR` writes into DIR.
const TRADEOFF_FILES: [&str; 5] = [
    "tradeoff.md",
    "tradeoff.csv",
    "errors.txt",
    "pareto.svg",
    "montage.png",
];

/// A file a command reads or writes, with the option that names it.
struct Named {
    flag: &'static str,
    path: PathBuf,
}

impl std::fmt::Display for Named {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.flag, self.path.display())
    }
}

/// A folder an output writes files `PREFIX*SUFFIX` into.
struct Folder {
    flag: &'static str,
    dir: PathBuf,
    prefix: &'static str,
    suffix: &'static str,
}

/// What a command reads and writes.
#[derive(Default)]
struct Files {
    inputs: Vec<Named>,
    outputs: Vec<Named>,
    folders: Vec<Folder>,
}

impl Files {
    fn input(&mut self, flag: &'static str, path: impl Into<PathBuf>) {
        self.inputs.push(Named {
            flag,
            path: path.into(),
        });
    }

    fn output(&mut self, flag: &'static str, path: impl Into<PathBuf>) {
        self.outputs.push(Named {
            flag,
            path: path.into(),
        });
    }

    /// An input given as a file name or a keyword (`auto`, `builtin`, ...).
    fn input_arg(&mut self, flag: &'static str, arg: Option<&str>, keywords: &[&str]) {
        if let Some(a) = arg.filter(|a| !keywords.contains(a)) {
            self.input(flag, a);
        }
    }

    /// The mesh and the files that come with it, with its `--q` checked.
    fn mesh(
        &mut self,
        mesh: &str,
        q: Option<&Path>,
        lod_file: Option<&Path>,
    ) -> anyhow::Result<()> {
        check_q(mesh, q)?;
        if mesh != "demo" {
            self.input("the mesh", mesh);
            if reader_of(Path::new(mesh)).is_none() {
                match q {
                    Some(q) => self.input("--q", q),
                    None => {
                        for c in q_candidates(Path::new(mesh))
                            .into_iter()
                            .filter(|c| c.exists())
                        {
                            self.input("the Q file", c);
                        }
                    }
                }
            }
        }
        if let Some(f) = lod_file {
            self.input("--lod-file", f);
        }
        Ok(())
    }

    fn mesh_args(&mut self, m: &MeshArgs) -> anyhow::Result<()> {
        self.mesh(&m.mesh, m.q.as_deref(), m.lod_file.as_deref())
    }
}

/// The reader other than PLOT3D that `path`'s extension selects.
fn reader_of(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "vtk" => Some("a VTK legacy file"),
        "vtu" => Some("a VTK XML file"),
        "off" => Some("an OFF file"),
        _ => None,
    }
}

/// Refuse `--q` where no PLOT3D reader will read it.
fn check_q(mesh: &str, q: Option<&Path>) -> anyhow::Result<()> {
    let Some(q) = q else { return Ok(()) };
    let what = if mesh == "demo" {
        Some("the embedded demo mesh")
    } else {
        reader_of(Path::new(mesh))
    };
    if let Some(what) = what {
        bail!(
            "--q {}: names the Q file of a PLOT3D mesh, but {mesh} is {what}; drop --q",
            q.display()
        );
    }
    Ok(())
}

/// Refuse an output that exists and is not a regular file, for the one
/// written by the core's atomic write (a pyramid), which would rename over
/// a device or a fifo.
fn regular_only(flag: &str, p: &Path) -> anyhow::Result<()> {
    if std::fs::metadata(p).is_ok_and(|m| !m.is_file()) {
        bail!(
            "{flag} {}: exists and is not a regular file; a pyramid goes to a regular file only",
            p.display()
        );
    }
    Ok(())
}

/// The files of `cmd`, with its `--q` checked.
fn files(cmd: &Command) -> anyhow::Result<Files> {
    let mut f = Files::default();
    match cmd {
        Command::Info(a) => f.mesh_args(&a.mesh)?,
        Command::Gen(a) => {
            f.output("--out", &a.out);
            if matches!(a.format, GenFormat::Plot3d) {
                if let Some(q) = q_candidates(&a.out).into_iter().next() {
                    f.output("--out (its Q file)", q);
                }
            }
        }
        Command::Convert(a) => {
            f.mesh_args(&a.mesh)?;
            f.output("--out", &a.out);
        }
        Command::Render(a) => {
            f.mesh_args(&a.mesh)?;
            f.input_arg("--camera", a.camera.as_deref(), &["auto"]);
            f.input_arg("--tf", a.tf.as_deref(), &["auto"]);
            for (flag, p) in [("--png", &a.png), ("--exr", &a.exr)] {
                if let Some(p) = p {
                    f.output(flag, p);
                }
            }
        }
        Command::Demo(a) => {
            f.output("--out", a.out.join("demo.vtu"));
            f.output("--out", a.out.join("demo.png"));
        }
        Command::Lod(a) => match &a.command {
            LodCommand::Build(b) => {
                f.mesh_args(&b.mesh)?;
                if let Some(o) = &b.out {
                    regular_only("--out", o)?;
                    f.output("--out", o);
                }
            }
            LodCommand::Info(_) => {}
        },
        Command::Path(a) => {
            f.mesh_args(&a.mesh)?;
            f.output("--out", &a.out);
        }
        Command::Replay(a) => {
            f.mesh_args(&a.mesh)?;
            f.input_arg("--path", Some(&a.path), &PATH_KINDS);
            f.input_arg("--tf", a.tf.as_deref(), &["auto"]);
            if let ErrorsArg::File(e) = &a.errors {
                f.input("--errors", e);
            }
            for (flag, p) in [("--report", &a.report), ("--csv", &a.csv)] {
                if let Some(p) = p {
                    f.output(flag, p);
                }
            }
            if let Some(h) = &a.html {
                f.output("--html", h);
                f.output("--html (its charts)", h.with_extension("svg"));
            }
            if let Some(d) = &a.frames_out {
                f.folders.push(Folder {
                    flag: "--frames-out",
                    dir: d.clone(),
                    prefix: "frame_",
                    suffix: ".png",
                });
            }
        }
        Command::Report(a) => {
            f.input("the report", &a.report);
            f.output("--out", &a.out);
            f.output("--out (its charts)", a.out.with_extension("svg"));
        }
        Command::Tradeoff(a) => {
            f.mesh(&a.mesh, a.q.as_deref(), a.lod_file.as_deref())?;
            f.input_arg("--tf", a.tf.as_deref(), &["auto"]);
            for name in TRADEOFF_FILES {
                f.output("--out", a.out.join(name));
            }
        }
        Command::View(a) => {
            f.mesh_args(&a.mesh)?;
            f.input_arg("--camera", a.camera.as_deref(), &["auto"]);
            f.input_arg("--tf", a.tf.as_deref(), &["auto"]);
            f.input_arg("--script", a.script.as_deref(), &["builtin"]);
            if let ErrorsArg::File(e) = &a.errors {
                f.input("--errors", e);
            }
            for (flag, p) in [
                ("--record", &a.record),
                ("--screenshot", &a.screenshot),
                ("--camera-out", &a.camera_out),
                ("--tf-out", &a.tf_out),
            ] {
                if let Some(p) = p {
                    f.output(flag, p);
                }
            }
        }
    }
    Ok(f)
}

/// A file as compared: its resolved path, and its device and inode when
/// it exists.
struct Identity {
    path: Option<PathBuf>,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of(p: &Path) -> Identity {
        #[cfg(unix)]
        let inode = {
            use std::os::unix::fs::MetadataExt;
            std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
        };
        #[cfg(not(unix))]
        let inode = None;
        Identity {
            path: resolve(p).ok(),
            inode,
        }
    }

    fn same(&self, o: &Identity) -> bool {
        (self.path.is_some() && self.path == o.path)
            || (self.inode.is_some() && self.inode == o.inode)
    }

    /// Whether this file is one `folder` gets written into.
    fn in_folder(&self, folder: &Folder) -> bool {
        let (Some(p), Ok(dir)) = (&self.path, resolve(&folder.dir)) else {
            return false;
        };
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        p.parent() == Some(dir.as_path())
            && name.starts_with(folder.prefix)
            && name.ends_with(folder.suffix)
    }
}

/// Refuse `cmd` if an output would replace one of its inputs or another
/// output, or if it gives `--q` for a mesh that is not PLOT3D.
pub fn check(cmd: &Command) -> anyhow::Result<()> {
    let f = files(cmd)?;
    let inputs: Vec<(&Named, Identity)> = f
        .inputs
        .iter()
        .map(|n| (n, Identity::of(&n.path)))
        .collect();
    let mut seen: Vec<(&Named, Identity)> = Vec::new();
    for out in &f.outputs {
        let id = Identity::of(&out.path);
        if let Some((inp, _)) = inputs.iter().find(|(_, iid)| id.same(iid)) {
            bail!("{out}: is also {inp} of this command; an output never replaces an input");
        }
        let shared = !is_char_device(&out.path);
        if let Some((other, _)) = seen.iter().find(|(_, oid)| shared && id.same(oid)) {
            bail!("{other} and {out} are the same file; give each output its own");
        }
        if let Some(d) = f.folders.iter().find(|d| id.in_folder(d)) {
            bail!(
                "{out}: is in {} {}, which gets {}*{} files; put it elsewhere",
                d.flag,
                d.dir.display(),
                d.prefix,
                d.suffix
            );
        }
        seen.push((out, id));
    }
    for d in &f.folders {
        if let Some((inp, _)) = inputs.iter().find(|(_, iid)| iid.in_folder(d)) {
            bail!(
                "{} {}: would overwrite {inp}, an input of this command; put the frames elsewhere",
                d.flag,
                d.dir.display()
            );
        }
    }
    Ok(())
}
