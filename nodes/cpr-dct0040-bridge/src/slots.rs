//! Lock-free latest-value slots between the serial thread and the DDS side of the composed
//! form (`composed.rs`): a sequence lock over atomics, one writer and any number of readers.
//!
//! A value is kept as `N` 64-bit words ([`Words`]), each an `AtomicU64`, so no reader ever
//! touches memory a writer is changing non-atomically. The writer makes the sequence odd,
//! stores the words, and makes it even again; a reader takes the words between two equal even
//! readings of the sequence (the fences are those of Boehm, "Can seqlocks get along with
//! programming language memory models?", 2012).
//!
//! Neither side waits: the writer never does, and a reader tries a bounded number of times
//! ([`READ_ATTEMPTS`]) and otherwise reports that no consistent value could be taken now
//! (the serial thread then keeps the value it had; a writer preempted in the middle of a
//! write cannot make the real-time reader spin). No allocation, no lock, no system call.

use std::sync::atomic::{fence, AtomicU64, Ordering};

/// How often a reader tries before giving up for this time.
pub const READ_ATTEMPTS: usize = 4;

/// A plain value that goes through a slot as `N` words, exactly (decode ∘ encode = id).
pub trait Words<const N: usize>: Sized {
    fn encode(&self) -> [u64; N];
    fn decode(words: &[u64; N]) -> Self;
}

/// What a successful read gives: the value and its version (the number of writes before
/// it, 1 for the first value; 0 never appears).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Versioned<T> {
    pub version: u64,
    pub value: T,
}

/// Why a read gave nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadMiss {
    /// Nothing written yet.
    Empty,
    /// A write was under way at every attempt.
    Busy,
}

/// One latest-value slot of `N` words. Only one thread may write (the owner of the
/// [`SeqSlot::write`] side by convention: the composed form gives each slot one writer).
#[derive(Debug)]
pub struct SeqSlot<const N: usize> {
    /// Twice the number of completed writes, plus one while a write is under way.
    sequence: AtomicU64,
    words: [AtomicU64; N],
}

impl<const N: usize> Default for SeqSlot<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> SeqSlot<N> {
    pub fn new() -> Self {
        SeqSlot {
            sequence: AtomicU64::new(0),
            words: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }

    /// Stores `value` as the latest (single writer).
    pub fn write<T: Words<N>>(&self, value: &T) {
        let words = value.encode();
        let s = self.sequence.load(Ordering::Relaxed);
        self.sequence.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (slot, w) in self.words.iter().zip(words) {
            slot.store(w, Ordering::Relaxed);
        }
        self.sequence.store(s.wrapping_add(2), Ordering::Release);
    }

    /// The number of completed writes (a cheap "anything new?" check).
    pub fn version(&self) -> u64 {
        self.sequence.load(Ordering::Acquire) / 2
    }

    /// The latest value, consistent (all words of the same write), in at most
    /// [`READ_ATTEMPTS`] tries.
    pub fn read<T: Words<N>>(&self) -> Result<Versioned<T>, ReadMiss> {
        for _ in 0..READ_ATTEMPTS {
            let before = self.sequence.load(Ordering::Acquire);
            if before == 0 {
                return Err(ReadMiss::Empty);
            }
            if before % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let mut words = [0u64; N];
            for (w, slot) in words.iter_mut().zip(&self.words) {
                *w = slot.load(Ordering::Relaxed);
            }
            fence(Ordering::Acquire);
            let after = self.sequence.load(Ordering::Relaxed);
            if after == before {
                return Ok(Versioned {
                    version: before / 2,
                    value: T::decode(&words),
                });
            }
            std::hint::spin_loop();
        }
        Err(ReadMiss::Busy)
    }

    /// The latest value if it is newer than version `seen`.
    pub fn read_newer<T: Words<N>>(&self, seen: u64) -> Option<Versioned<T>> {
        if self.version() == seen {
            return None;
        }
        self.read().ok().filter(|v| v.version != seen)
    }
}

/// An `f64` as a word and back, bit for bit (NaN payloads and −0 included).
pub fn f(word: u64) -> f64 {
    f64::from_bits(word)
}

/// A word of an `f64`.
pub fn w(x: f64) -> u64 {
    x.to_bits()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    /// A value whose words must all come from the same write: k, k², −k, k + 0.5.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Probe([f64; 4]);

    impl Probe {
        fn of(k: u64) -> Probe {
            let k = k as f64;
            Probe([k, k * k, -k, k + 0.5])
        }
        fn consistent(&self) -> bool {
            let k = self.0[0];
            self.0 == [k, k * k, -k, k + 0.5]
        }
    }

    impl Words<4> for Probe {
        fn encode(&self) -> [u64; 4] {
            self.0.map(w)
        }
        fn decode(words: &[u64; 4]) -> Self {
            Probe(words.map(f))
        }
    }

    #[test]
    fn a_slot_gives_the_latest_value_with_its_version() {
        let slot = SeqSlot::<4>::new();
        assert_eq!(slot.read::<Probe>(), Err(ReadMiss::Empty));
        assert_eq!(slot.version(), 0);
        slot.write(&Probe::of(3));
        slot.write(&Probe::of(7));
        let v = slot.read::<Probe>().unwrap();
        assert_eq!((v.version, v.value), (2, Probe::of(7)));
        assert_eq!(slot.read_newer::<Probe>(2), None);
        assert_eq!(
            slot.read_newer::<Probe>(1).map(|v| v.value),
            Some(Probe::of(7))
        );
    }

    #[test]
    fn values_survive_the_words_bit_for_bit() {
        let slot = SeqSlot::<4>::new();
        let odd = Probe([f64::NAN, -0.0, f64::INFINITY, f64::MIN_POSITIVE]);
        slot.write(&odd);
        let back = slot.read::<Probe>().unwrap().value;
        assert_eq!(back.0.map(f64::to_bits), odd.0.map(f64::to_bits));
    }

    #[test]
    fn a_reader_never_waits_for_a_write_under_way() {
        let slot = SeqSlot::<4>::new();
        slot.write(&Probe::of(1));
        // A writer stopped in the middle of a write (sequence odd): the reader gives up
        // after its attempts instead of spinning.
        slot.sequence.fetch_add(1, Ordering::AcqRel);
        assert_eq!(slot.read::<Probe>(), Err(ReadMiss::Busy));
        slot.sequence.fetch_add(1, Ordering::AcqRel);
        assert!(slot.read::<Probe>().is_ok());
    }

    #[test]
    fn concurrent_readers_see_only_whole_writes_in_order() {
        let slot = Arc::new(SeqSlot::<4>::new());
        let done = Arc::new(AtomicBool::new(false));
        // The writer writes until the readers have seen enough of its writes go by.
        let writer = {
            let (slot, done) = (Arc::clone(&slot), Arc::clone(&done));
            std::thread::spawn(move || {
                let mut k = 0u64;
                while !done.load(Ordering::Acquire) {
                    k += 1;
                    slot.write(&Probe::of(k));
                }
                k
            })
        };
        let readers: Vec<_> = (0..2)
            .map(|_| {
                let slot = Arc::clone(&slot);
                std::thread::spawn(move || {
                    let (mut reads, mut busy, mut changes, mut last) = (0u64, 0u64, 0u64, 0u64);
                    let start = std::time::Instant::now();
                    // Until 200 different writes were read while the writer runs (5 s at most;
                    // the readers yield now and then, so that the writer gets a core of two).
                    while changes < 200 && start.elapsed() < std::time::Duration::from_secs(5) {
                        if reads % 64 == 63 {
                            std::thread::yield_now();
                        }
                        match slot.read::<Probe>() {
                            Ok(v) => {
                                assert!(v.value.consistent(), "torn read {:?}", v.value);
                                // The version is the write's number: value k is write k.
                                assert_eq!(v.value.0[0] as u64, v.version);
                                assert!(v.version >= last, "went back {last} → {}", v.version);
                                changes += u64::from(v.version != last);
                                last = v.version;
                                reads += 1;
                            }
                            Err(ReadMiss::Busy) => busy += 1,
                            Err(ReadMiss::Empty) => {}
                        }
                    }
                    (reads, busy, changes)
                })
            })
            .collect();
        for r in readers {
            let (reads, busy, changes) = r.join().unwrap();
            eprintln!("{reads} consistent reads of {changes} different writes, {busy} busy");
            assert!(
                changes >= 200,
                "only {changes} writes seen while the writer ran"
            );
        }
        done.store(true, Ordering::Release);
        let writes = writer.join().unwrap();
        let end = slot.read::<Probe>().unwrap();
        assert_eq!((end.version, end.value), (writes, Probe::of(writes)));
    }
}
