//! Counting what arrived against what was sent: per topic and per publisher (writer GUID),
//! DDS sample sequence numbers increase by one, so a jump is a gap of lost samples.

use std::collections::HashMap;

/// Counters of one recorded topic.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TopicStats {
    pub name: String,
    pub type_name: String,
    /// Samples accepted (handed to the bag writer or dropped by a full queue).
    pub received: u64,
    /// Samples the publishers sent that never arrived (sequence-number jumps).
    pub lost: u64,
    /// Samples seen twice (by a second reader of the same topic), not recorded again.
    pub duplicates: u64,
    /// Samples dropped because the bag writer's queue was full.
    pub dropped: u64,
    /// Log time of the last recorded message, ns.
    pub last_log_time_ns: u64,
    /// Last sequence number per publisher.
    writers: HashMap<[u8; 16], i64>,
}

impl TopicStats {
    pub fn new(name: &str, type_name: &str) -> TopicStats {
        TopicStats {
            name: name.to_string(),
            type_name: type_name.to_string(),
            ..Default::default()
        }
    }

    /// Accounts one sample of publisher `writer` with sequence number `sequence`; false
    /// when it was seen already (record it once only).
    pub fn accept(&mut self, writer: [u8; 16], sequence: i64) -> bool {
        match self.writers.get(&writer).copied() {
            Some(last) if sequence <= last => {
                self.duplicates += 1;
                false
            }
            last => {
                if let Some(last) = last {
                    self.lost += (sequence - last - 1) as u64;
                }
                self.writers.insert(writer, sequence);
                self.received += 1;
                true
            }
        }
    }

    /// The log time of a message received at `receive_ns`: its receive time, but never
    /// before the previous message's, so a topic's log times rise in file order (a reliable
    /// reader hands over a repaired sample after later ones from another publisher).
    pub fn log_time(&mut self, receive_ns: u64) -> u64 {
        self.last_log_time_ns = self.last_log_time_ns.max(receive_ns);
        self.last_log_time_ns
    }

    /// Publishers seen on this topic.
    pub fn publishers(&self) -> usize {
        self.writers.len()
    }
}

/// Counters of the whole recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Totals {
    pub received: u64,
    pub lost: u64,
    pub dropped: u64,
}

/// Sums over topics.
pub fn totals(topics: &[TopicStats]) -> Totals {
    topics.iter().fold(Totals::default(), |mut t, s| {
        t.received += s.received;
        t.lost += s.lost;
        t.dropped += s.dropped;
        t
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequence_jumps_are_gaps_and_repeats_duplicates() {
        let mut s = TopicStats::new("/t", "std_msgs/msg/Bool");
        let a = [1u8; 16];
        let b = [2u8; 16];
        // A late joiner starts anywhere: no gap before the first sample.
        assert!(s.accept(a, 17));
        assert!(s.accept(a, 18));
        assert!(s.accept(a, 21)); // 19, 20 lost
        assert!(!s.accept(a, 21)); // the second reader's copy
        assert!(!s.accept(a, 20)); // too late: already counted lost
        assert!(s.accept(b, 1));
        assert!(s.accept(b, 2));
        assert_eq!((s.received, s.lost, s.duplicates), (5, 2, 2));
        assert_eq!(s.publishers(), 2);
        assert_eq!(s.log_time(5), 5);
        assert_eq!(s.log_time(3), 5);
        assert_eq!(s.log_time(7), 7);
        let t = totals(&[s.clone(), s]);
        assert_eq!((t.received, t.lost), (10, 4));
    }
}
