//! The few POSIX calls the simulator needs, wrapped: a raw pseudo-terminal pair, `ppoll`
//! with a sub-millisecond timeout, raw/non-blocking modes, SIGINT/SIGTERM to a flag.
//!
//! Every `unsafe` block of the crate is here, each with its reason.

use std::ffi::CStr;
use std::fs::File;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

fn cvt(r: libc::c_int) -> io::Result<libc::c_int> {
    if r < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(r)
    }
}

/// A pseudo-terminal: the master (the drive's side) and an open slave fd, kept open so
/// the master never sees a hang-up while no PC has the slave open.
#[derive(Debug)]
pub struct Pty {
    /// Master side, non-blocking.
    pub master: File,
    /// Slave side (held open; raw mode).
    pub slave: OwnedFd,
    /// Path of the slave device, e.g. `/dev/pts/3`.
    pub slave_path: PathBuf,
}

/// Opens a new pty pair with the slave in raw mode (no echo, no line discipline) and the
/// master non-blocking.
pub fn open_pty() -> io::Result<Pty> {
    // SAFETY: posix_openpt has no memory-safety preconditions; the fd it returns is owned
    // by the OwnedFd immediately.
    let master_fd = cvt(unsafe { libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY) })?;
    // SAFETY: master_fd is a freshly opened, owned descriptor.
    let master = unsafe { OwnedFd::from_raw_fd(master_fd) };
    // SAFETY: valid master fd.
    cvt(unsafe { libc::grantpt(master.as_raw_fd()) })?;
    // SAFETY: valid master fd.
    cvt(unsafe { libc::unlockpt(master.as_raw_fd()) })?;
    let mut buf = [0 as libc::c_char; 128];
    // SAFETY: buf is writable for buf.len() bytes; ptsname_r NUL-terminates on success.
    let r = unsafe { libc::ptsname_r(master.as_raw_fd(), buf.as_mut_ptr(), buf.len()) };
    if r != 0 {
        return Err(io::Error::from_raw_os_error(r));
    }
    // SAFETY: NUL-terminated by ptsname_r (checked success above), within buf.
    let name = unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    let slave_path = PathBuf::from(name);
    let slave: OwnedFd = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags_noctty()
        .open(&slave_path)?
        .into();
    set_raw(slave.as_raw_fd())?;
    set_nonblocking(master.as_raw_fd())?;
    Ok(Pty {
        master: File::from(master),
        slave,
        slave_path,
    })
}

trait NoCtty {
    fn custom_flags_noctty(&mut self) -> &mut Self;
}

impl NoCtty for std::fs::OpenOptions {
    fn custom_flags_noctty(&mut self) -> &mut Self {
        use std::os::unix::fs::OpenOptionsExt;
        self.custom_flags(libc::O_NOCTTY)
    }
}

/// Puts a terminal in raw mode (cfmakeraw): 8 bits, no echo, no translation.
pub fn set_raw(fd: RawFd) -> io::Result<()> {
    // SAFETY: termios is plain data; zeroed is a valid bit pattern, filled by tcgetattr.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: fd is valid for the call; t is a valid pointer.
    cvt(unsafe { libc::tcgetattr(fd, &mut t) })?;
    // SAFETY: t is a valid termios.
    unsafe { libc::cfmakeraw(&mut t) };
    t.c_cc[libc::VMIN] = 1;
    t.c_cc[libc::VTIME] = 0;
    // SAFETY: fd valid, t valid.
    cvt(unsafe { libc::tcsetattr(fd, libc::TCSANOW, &t) })?;
    Ok(())
}

/// Sets O_NONBLOCK.
pub fn set_nonblocking(fd: RawFd) -> io::Result<()> {
    // SAFETY: fcntl on a valid fd with integer arguments.
    let flags = cvt(unsafe { libc::fcntl(fd, libc::F_GETFL) })?;
    // SAFETY: as above.
    cvt(unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) })?;
    Ok(())
}

/// Discards unread input of a terminal (tcflush TCIFLUSH).
pub fn flush_input(fd: RawFd) -> io::Result<()> {
    // SAFETY: valid fd, integer argument.
    cvt(unsafe { libc::tcflush(fd, libc::TCIFLUSH) })?;
    Ok(())
}

/// Waits until `fd` is readable or `timeout` passes (ns resolution, `ppoll`). Returns
/// whether it is readable (or hung up). EINTR counts as "not readable".
pub fn wait_readable(fd: RawFd, timeout: Duration) -> io::Result<bool> {
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd; ts valid; null sigmask means "unchanged".
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if r < 0 {
        let e = io::Error::last_os_error();
        if e.kind() == io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(e);
    }
    Ok(r > 0 && pfd.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLERR) != 0)
}

/// Asks the kernel for 1 µs timer slack (default 50 µs) so `ppoll` wakes on time: a reply
/// is due within tens of µs of its wire time. Best effort (Linux only).
pub fn tighten_timer_slack() {
    #[cfg(target_os = "linux")]
    // SAFETY: prctl(PR_SET_TIMERSLACK, ns) takes integer arguments only.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1000 as libc::c_ulong, 0, 0, 0);
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Installs SIGINT/SIGTERM handlers that set a flag (no SA_RESTART: a blocked `ppoll`
/// returns at once). Returns the flag.
pub fn install_stop_signals() -> &'static AtomicBool {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: sigaction is plain data; the handler only stores to an atomic, which is
        // async-signal-safe.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as usize;
            sa.sa_flags = 0;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
    &STOP
}

/// Whether a stop signal has arrived.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Points the symlink `link` at `target`, replacing an existing symlink atomically
/// (create beside it, rename over). Refuses to replace anything that is not a symlink.
pub fn replace_symlink(target: &Path, link: &Path) -> io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(link) {
        if !meta.file_type().is_symlink() {
            return Err(io::Error::new(
                io::ErrorKind::AlreadyExists,
                format!("{} exists and is not a symlink", link.display()),
            ));
        }
    }
    let mut tmp = link.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp)?;
    std::fs::rename(&tmp, link)
}

/// Removes the symlink at `link` if it is one.
pub fn remove_symlink(link: &Path) {
    if let Ok(meta) = std::fs::symlink_metadata(link) {
        if meta.file_type().is_symlink() {
            let _ = std::fs::remove_file(link);
        }
    }
}
