//! Temporary files that an interrupt does not leave behind.
//!
//! Every output is written to a temporary file beside its target and
//! renamed over it ([`crate::output`]). The temporaries that exist at any
//! moment are listed here, and SIGINT and SIGTERM remove them before the
//! process dies of the signal.
//!
//! Why it looks as it does: a signal handler may only call
//! async-signal-safe functions, which rules out locks, allocation and path
//! handling. So the handler does one thing: it writes the signal's number
//! into a pipe. A thread started by [`install`] waits on the other end;
//! when a byte arrives it takes the registry's lock, removes every listed
//! file and, still holding the lock (so that no new temporary is created
//! behind its back), restores the default action and raises the signal
//! again, so the exit status says what killed the process. A temporary is
//! created under the same lock ([`create`]), so none is ever made after the
//! sweep. `kill -9` cannot be caught; [`crate::output`] names temporaries
//! with their process id so that a later run removes those of dead ones.
//!
//! The core writes some files itself (the level-of-detail cache, `gen`'s
//! meshes, the trade-off chart) through `tetcast_core::io::write_atomic`;
//! [`install`] gives it hooks that create and unlist its temporaries here,
//! under the same lock, so an interrupt removes those too.
//!
//! For tests only, [`PAUSE_ENV`] names a fifo that the creation of a core
//! temporary opens for writing once the temporary is listed and the lock
//! released: the write then waits there (no reader comes), so a test can
//! signal a process that certainly holds a live core temporary.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The temporary files that exist now.
static TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temps() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic elsewhere while holding the lock leaves the list intact.
    TEMPS.lock().unwrap_or_else(|e| e.into_inner())
}

/// A registered temporary file: removed (and forgotten) when dropped,
/// unless [`Temp::persist`] renamed it into place.
pub struct Temp {
    path: PathBuf,
    done: bool,
}

impl Temp {
    /// Rename the temporary over `target` and forget it.
    pub fn persist(mut self, target: &Path) -> std::io::Result<()> {
        std::fs::rename(&self.path, target)?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        let mut list = temps();
        if !self.done {
            let _ = std::fs::remove_file(&self.path);
        }
        unlist(&mut list, &self.path);
    }
}

/// Forget the last listing of `path` in `list`.
fn unlist(list: &mut Vec<PathBuf>, path: &Path) {
    if let Some(i) = list.iter().rposition(|p| p == path) {
        list.swap_remove(i);
    }
}

/// Create the new file `path` (it must not exist) and register it, so that
/// an interrupt removes it.
pub fn create(path: PathBuf) -> std::io::Result<(File, Temp)> {
    let mut list = temps();
    let file = tetcast_core::io::create_new(&path)?;
    list.push(path.clone());
    Ok((file, Temp { path, done: false }))
}

/// Tests only: a fifo opened for writing after each core temporary is
/// listed (see the module doc).
pub const PAUSE_ENV: &str = "TETCAST_TEST_PAUSE_AFTER_TEMP";

/// The core's `write_atomic` creating its temporary `path` (it removed any
/// leftover of the same name first): made new and listed under the lock,
/// like [`create`]'s. Being new, it cannot be a fifo whose open would block
/// under the lock, and so block the sweep of an interrupt.
fn create_listed(path: &Path) -> std::io::Result<File> {
    let mut list = temps();
    let file = tetcast_core::io::create_new(path)?;
    list.push(path.to_path_buf());
    drop(list);
    if let Some(fifo) = std::env::var_os(PAUSE_ENV) {
        let _ = std::fs::OpenOptions::new().write(true).open(fifo);
    }
    Ok(file)
}

/// The core's `write_atomic` has renamed or removed its temporary `path`.
fn forget_listed(path: &Path) {
    unlist(&mut temps(), path);
}

/// Remove every registered temporary, then die of `sig` as if no handler
/// had been installed. Never returns.
#[cfg(unix)]
fn sweep_and_die(sig: libc::c_int) {
    let list = temps();
    for p in list.iter() {
        let _ = std::fs::remove_file(p);
    }
    // SAFETY: restoring the default action and raising the signal again;
    // the lock stays held, so no temporary is created meanwhile.
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
        libc::_exit(128 + sig);
    }
}

#[cfg(unix)]
mod unix {
    use std::sync::atomic::{AtomicI32, Ordering};

    /// The write end of the pipe the handler reports signals into.
    pub static PIPE: AtomicI32 = AtomicI32::new(-1);

    /// The handler: one `write` of the signal's number, which is
    /// async-signal-safe.
    pub extern "C" fn on_signal(sig: libc::c_int) {
        let fd = PIPE.load(Ordering::Relaxed);
        if fd >= 0 {
            let b = sig as u8;
            // SAFETY: writing one byte from a live local to an open pipe.
            unsafe {
                libc::write(fd, (&b as *const u8).cast(), 1);
            }
        }
    }

    /// Wait for a signal's byte on `fd`, then sweep and die.
    pub fn watch(fd: libc::c_int) {
        loop {
            let mut b = 0u8;
            // SAFETY: reading one byte into a live local.
            let n = unsafe { libc::read(fd, (&mut b as *mut u8).cast(), 1) };
            if n == 1 {
                super::sweep_and_die(libc::c_int::from(b));
            }
            if n == 0 || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
                return;
            }
        }
    }
}

/// Install the SIGINT and SIGTERM handlers and start their thread, and the
/// hooks of the core's atomic writes (whatever the platform). Without
/// them (a platform without signals, or no pipe or thread to be had) an
/// interrupt leaves temporaries for the next run to remove.
pub fn install() {
    tetcast_core::io::set_temp_hooks(tetcast_core::io::TempHooks {
        create: create_listed,
        forget: forget_listed,
    });
    #[cfg(unix)]
    {
        let mut fds = [0 as libc::c_int; 2];
        // SAFETY: `pipe` fills the two descriptors of a live array.
        if unsafe { libc::pipe(fds.as_mut_ptr()) } != 0 {
            return;
        }
        for fd in fds {
            // SAFETY: marking our own descriptors close-on-exec.
            unsafe {
                libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC);
            }
        }
        let read = fds[0];
        if std::thread::Builder::new()
            .name("tetcast-signals".into())
            .spawn(move || unix::watch(read))
            .is_err()
        {
            return;
        }
        unix::PIPE.store(fds[1], std::sync::atomic::Ordering::Relaxed);
        for sig in [libc::SIGINT, libc::SIGTERM] {
            // SAFETY: installing a handler that only writes to a pipe;
            // SA_RESTART keeps the work's own system calls from failing.
            unsafe {
                let mut act: libc::sigaction = std::mem::zeroed();
                act.sa_sigaction =
                    unix::on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                act.sa_flags = libc::SA_RESTART;
                libc::sigemptyset(&mut act.sa_mask);
                libc::sigaction(sig, &act, std::ptr::null_mut());
            }
        }
    }
}
