//! A read-only memory map of a volume file whose faults are contained (SPEC §5: volumes
//! stream from a map, and there is no second copy).
//!
//! A map of a file that another program truncates faults with SIGBUS as soon as a read
//! touches a page past the new end; by default that kills the process. Programs that map
//! files either accept that or contain it; this module contains it, the way long-running
//! mappers do:
//!
//! - every [`GuardedMap`] registers its address range in a fixed table of lock-free slots;
//! - one SIGBUS handler, installed the first time a map is made (`SA_SIGINFO |
//!   SA_ONSTACK`, so it also runs on the alternate stack Rust's runtime sets up), looks the
//!   faulting address up in that table. Inside a registered map it maps an anonymous zero
//!   page over the faulting page (`MAP_FIXED`), flags that map and returns: the read
//!   retries and sees zeros, so the copy in progress finishes instead of dying;
//! - any other fault is chained to the handler that was installed before ours (Rust's own,
//!   which reports stack overflows on guard pages), or, where there was none, gets the
//!   default disposition back and re-faults: its behaviour is exactly what it was.
//!
//! The handler does only async-signal-safe work: atomic loads and stores, `mmap` and
//! `sigaction`, no allocation, no lock. (`mmap` is not on POSIX's list, but on Linux it is
//! the plain system call, and it is what guarded mappers call there.)
//!
//! A reader then checks [`GuardedMap::faulted`] and the file's length after each slab (the
//! caller, [`crate::volume::format::VolumeFile`], does): either one shows the file shrank,
//! and the slab's bytes, zeros where the pages were gone, are thrown away with a
//! [`crate::volume::VolumeError::Changed`] naming the file and both sizes. A truncation that
//! ends inside a page is not a fault at all (the page's tail reads as zeros), which is why
//! the length is checked too.
//!
//! Only Linux maps: elsewhere [`GuardedMap::new`] says `Unsupported` and the caller reads
//! with positioned reads, as it also does for a file that cannot be mapped.

use std::fs::File;
use std::io;

/// A read-only map of a whole file whose SIGBUS faults are contained.
#[derive(Debug)]
pub struct GuardedMap {
    map: memmap2::Mmap,
    #[cfg(target_os = "linux")]
    slot: &'static guard::Slot,
}

impl GuardedMap {
    /// Maps `file` read-only, advises sequential access and registers the range with the
    /// fault guard. Fails where mapping is not possible (another platform, a file that
    /// cannot be mapped, every guard slot taken); the caller then reads instead.
    pub fn new(file: &File) -> io::Result<Self> {
        #[cfg(target_os = "linux")]
        {
            // SAFETY: the map is read-only and private to this process; the bytes under it
            // may change when another program writes the file, which readers accept (they
            // copy, never keep references past a slab), and a truncation is contained by the
            // guard registered below before any byte is read.
            let map = unsafe { memmap2::MmapOptions::new().map(file)? };
            if map.is_empty() {
                return Err(io::Error::new(io::ErrorKind::InvalidInput, "empty file"));
            }
            // Advice only helps read-ahead: a platform that declines it still maps.
            let _ = map.advise(memmap2::Advice::Sequential);
            let start = map.as_ptr() as usize;
            let slot = guard::register(start, start + map.len())?;
            Ok(Self { map, slot })
        }
        #[cfg(not(target_os = "linux"))]
        {
            let _ = file;
            Err(io::Error::new(
                io::ErrorKind::Unsupported,
                "guarded maps exist on Linux only",
            ))
        }
    }

    /// The mapped bytes. A page another program truncated away reads as zeros (after the
    /// fault that [`Self::faulted`] then reports).
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }

    /// Whether a read of this map has faulted (the file shrank under it). Sticky.
    pub fn faulted(&self) -> bool {
        #[cfg(target_os = "linux")]
        {
            self.slot.faulted()
        }
        #[cfg(not(target_os = "linux"))]
        {
            false
        }
    }
}

#[cfg(target_os = "linux")]
impl Drop for GuardedMap {
    fn drop(&mut self) {
        // Unregistered before the map itself is unmapped (the field drops after this).
        guard::release(self.slot);
    }
}

#[cfg(target_os = "linux")]
mod guard {
    //! The slot table and the SIGBUS handler.

    use std::io;
    use std::sync::Once;
    use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};

    const FREE: u8 = 0;
    const CLAIMED: u8 = 1;
    const ACTIVE: u8 = 2;

    /// One registered map: its address range and whether a read of it faulted.
    #[derive(Debug)]
    pub struct Slot {
        state: AtomicU8,
        start: AtomicUsize,
        end: AtomicUsize,
        faulted: AtomicBool,
    }

    impl Slot {
        const fn new() -> Self {
            Self {
                state: AtomicU8::new(FREE),
                start: AtomicUsize::new(0),
                end: AtomicUsize::new(0),
                faulted: AtomicBool::new(false),
            }
        }

        pub fn faulted(&self) -> bool {
            self.faulted.load(Ordering::Acquire)
        }

        fn contains(&self, addr: usize) -> bool {
            self.state.load(Ordering::Acquire) == ACTIVE
                && (self.start.load(Ordering::Relaxed)..self.end.load(Ordering::Relaxed))
                    .contains(&addr)
        }
    }

    /// How many maps may be guarded at once (each open volume file holds one; the residency
    /// loads one at a time, headless renders a few).
    const SLOTS: usize = 64;

    static TABLE: [Slot; SLOTS] = [const { Slot::new() }; SLOTS];
    static PAGE: AtomicUsize = AtomicUsize::new(0);
    /// The SIGBUS disposition before ours, written once before ours is installed.
    static mut PREVIOUS: Option<libc::sigaction> = None;
    static INSTALL: Once = Once::new();
    static INSTALLED: AtomicBool = AtomicBool::new(false);

    pub fn register(start: usize, end: usize) -> io::Result<&'static Slot> {
        INSTALL.call_once(install);
        if !INSTALLED.load(Ordering::Acquire) {
            return Err(io::Error::other("the SIGBUS guard could not be installed"));
        }
        for slot in &TABLE {
            if slot
                .state
                .compare_exchange(FREE, CLAIMED, Ordering::Acquire, Ordering::Relaxed)
                .is_ok()
            {
                slot.start.store(start, Ordering::Relaxed);
                slot.end.store(end, Ordering::Relaxed);
                slot.faulted.store(false, Ordering::Relaxed);
                slot.state.store(ACTIVE, Ordering::Release);
                return Ok(slot);
            }
        }
        Err(io::Error::other(format!(
            "all {SLOTS} guarded map slots are in use"
        )))
    }

    pub fn release(slot: &Slot) {
        slot.state.store(FREE, Ordering::Release);
    }

    fn install() {
        // SAFETY: sysconf has no preconditions.
        let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
        let Ok(page) = usize::try_from(page) else {
            log::warn!("no page size ({page}): volumes are read, not mapped");
            return;
        };
        PAGE.store(page, Ordering::Relaxed);
        // SAFETY: a zeroed sigaction is a valid value to fill in; `sigaction` reads `ours`
        // and writes `previous`, both live for the calls; PREVIOUS is written here, inside
        // `Once`, before the handler that reads it can run, and never again.
        unsafe {
            let mut ours: libc::sigaction = std::mem::zeroed();
            ours.sa_sigaction = on_sigbus as *const () as usize;
            ours.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
            libc::sigemptyset(&mut ours.sa_mask);
            let mut previous: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(libc::SIGBUS, std::ptr::null(), &mut previous) != 0 {
                log::warn!("cannot read the SIGBUS disposition: volumes are read, not mapped");
                return;
            }
            PREVIOUS = Some(previous);
            if libc::sigaction(libc::SIGBUS, &ours, std::ptr::null_mut()) != 0 {
                log::warn!("cannot install the SIGBUS guard: volumes are read, not mapped");
                return;
            }
        }
        INSTALLED.store(true, Ordering::Release);
    }

    /// The SIGBUS handler: a fault inside a registered map gets a zero page and a flag;
    /// anything else goes where it went before.
    extern "C" fn on_sigbus(
        signal: libc::c_int,
        info: *mut libc::siginfo_t,
        ctx: *mut libc::c_void,
    ) {
        // SAFETY: the kernel passes a valid siginfo_t to an SA_SIGINFO handler.
        let addr = unsafe { (*info).si_addr() } as usize;
        let page = PAGE.load(Ordering::Relaxed);
        if let Some(slot) = TABLE.iter().find(|s| s.contains(addr)) {
            let base = addr & !(page - 1);
            // SAFETY: the page lies inside a live map this process registered; replacing it
            // with an anonymous read-only zero page changes only what that map's readers
            // see, and munmap of the map later removes it with the rest.
            let zero = unsafe {
                libc::mmap(
                    base as *mut libc::c_void,
                    page,
                    libc::PROT_READ,
                    libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_FIXED,
                    -1,
                    0,
                )
            };
            if zero != libc::MAP_FAILED {
                slot.faulted.store(true, Ordering::Release);
                return;
            }
        }
        chain(signal, info, ctx);
    }

    /// Hands a fault that is not ours to the previous disposition.
    fn chain(signal: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
        // SAFETY: PREVIOUS was written once before this handler was installed.
        let previous = unsafe { *std::ptr::addr_of!(PREVIOUS) };
        let Some(previous) = previous else {
            return default(signal);
        };
        let handler = previous.sa_sigaction;
        if handler == libc::SIG_DFL || handler == libc::SIG_IGN {
            // Ignoring a hardware fault would loop: both mean the default here.
            return default(signal);
        }
        if previous.sa_flags & libc::SA_SIGINFO != 0 {
            type Action = extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void);
            // SAFETY: with SA_SIGINFO the previous handler has the three-argument form.
            let action: Action = unsafe { std::mem::transmute(handler) };
            action(signal, info, ctx);
        } else {
            type Handler = extern "C" fn(libc::c_int);
            // SAFETY: without SA_SIGINFO the previous handler has the one-argument form.
            let plain: Handler = unsafe { std::mem::transmute(handler) };
            plain(signal);
        }
    }

    /// Restores the default disposition and returns: the faulting instruction runs again,
    /// faults again and the process ends by the signal, as it would have without us.
    fn default(signal: libc::c_int) {
        // SAFETY: a zeroed sigaction with SIG_DFL is the default disposition.
        unsafe {
            let mut dfl: libc::sigaction = std::mem::zeroed();
            dfl.sa_sigaction = libc::SIG_DFL;
            libc::sigaction(signal, &dfl, std::ptr::null_mut());
        }
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use std::io::Write;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("nebulon-mapped-{name}-{}", std::process::id()))
    }

    #[test]
    fn a_truncated_map_reads_zeros_and_is_flagged_instead_of_killing_the_process() {
        let path = temp("truncate");
        let page = 4096usize;
        let mut f = File::create(&path).expect("create");
        f.write_all(&vec![7u8; 8 * page]).expect("write");
        drop(f);
        let file = File::open(&path).expect("open");
        let map = GuardedMap::new(&file).expect("map");
        assert_eq!(map.bytes()[5 * page], 7);
        assert!(!map.faulted());
        File::options()
            .write(true)
            .open(&path)
            .and_then(|f| f.set_len(2 * page as u64))
            .expect("truncate");
        // Pages 2..8 are gone: reading them faults, and the guard turns each fault into a
        // zero page.
        let sum: u64 = map.bytes().iter().map(|&b| b as u64).sum();
        assert!(map.faulted(), "the fault was seen");
        assert_eq!(sum, 7 * 2 * page as u64, "the surviving pages, then zeros");
        drop(map);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn two_maps_are_flagged_apart() {
        let (a, b) = (temp("a"), temp("b"));
        for p in [&a, &b] {
            std::fs::write(p, vec![1u8; 4 * 4096]).expect("write");
        }
        let (fa, fb) = (File::open(&a).expect("a"), File::open(&b).expect("b"));
        let (ma, mb) = (
            GuardedMap::new(&fa).expect("map a"),
            GuardedMap::new(&fb).expect("map b"),
        );
        File::options()
            .write(true)
            .open(&b)
            .and_then(|f| f.set_len(0))
            .expect("truncate b");
        assert_eq!(mb.bytes()[3 * 4096], 0);
        assert_eq!(ma.bytes()[3 * 4096], 1);
        assert!(mb.faulted() && !ma.faulted());
        for p in [a, b] {
            let _ = std::fs::remove_file(p);
        }
    }

    /// A fault outside every registered map keeps its default behaviour: a child process
    /// that reads past the end of a plain (unguarded) map of a truncated file dies by
    /// SIGBUS, with the guard installed.
    #[test]
    fn a_fault_outside_the_guarded_maps_still_kills_by_sigbus() {
        const CHILD: &str = "NEBULON_MAPPED_TEST_CHILD";
        // The child names its files after the parent, which removes them.
        let tmp = |name: &str, tag: &str| {
            std::env::temp_dir().join(format!("nebulon-mapped-{name}-{tag}"))
        };
        if let Some(tag) = std::env::var_os(CHILD) {
            let tag = tag.to_string_lossy();
            let path = tmp("child", &tag);
            std::fs::write(&path, vec![1u8; 4 * 4096]).expect("write");
            let guarded_file = File::open(&path).expect("open");
            let _guarded = GuardedMap::new(&guarded_file).expect("the guard is installed");
            let other = tmp("child-other", &tag);
            std::fs::write(&other, vec![1u8; 4 * 4096]).expect("write");
            let file = File::open(&other).expect("open");
            // SAFETY: deliberately unsafe: this map is not guarded and the process is
            // expected to die reading it.
            let raw = unsafe { memmap2::Mmap::map(&file).expect("map") };
            File::options()
                .write(true)
                .open(&other)
                .and_then(|f| f.set_len(0))
                .expect("truncate");
            let v = std::hint::black_box(&raw[3 * 4096]);
            panic!("read {v} from a truncated unguarded map without a signal");
        }
        let exe = std::env::current_exe().expect("test binary");
        let status = std::process::Command::new(exe)
            .args([
                "--exact",
                "volume::mapped::tests::a_fault_outside_the_guarded_maps_still_kills_by_sigbus",
                "--nocapture",
            ])
            .env(CHILD, std::process::id().to_string())
            .output()
            .expect("run the child")
            .status;
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(
            status.signal(),
            Some(libc::SIGBUS),
            "the child ended by {status:?}, not by SIGBUS"
        );
        for name in ["child", "child-other"] {
            let _ = std::fs::remove_file(tmp(name, &std::process::id().to_string()));
        }
    }
}
