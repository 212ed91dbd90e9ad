//! Per-topic counters: samples received, sequence gaps, drops.

use crate::messages::{TOPIC_COUNT, Topic};

/// What one `header.seq` says about the stream it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqEvent {
    /// The first sample seen on the stream (whatever its seq: the recorder may join late).
    First,
    /// `seq == previous + 1`.
    Next,
    /// `seq == 1` after another value: the publisher started again (a new run or a restarted
    /// process; every publisher numbers its samples from 1). Not a gap.
    Restart,
    /// Any other seq: samples were lost (`missing > 0`), repeated or reordered (`missing ==
    /// 0`, seq not after the previous one).
    Gap {
        /// Number of seqs skipped, `seq - previous - 1` (0 if `seq <= previous`).
        missing: u64,
    },
}

/// Follows the `header.seq` of one publisher's stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqTracker {
    last: Option<u64>,
}

impl SeqTracker {
    /// A tracker that has seen nothing.
    pub const fn new() -> Self {
        SeqTracker { last: None }
    }

    /// Classifies `seq` against the previous one and remembers it.
    pub fn observe(&mut self, seq: u64) -> SeqEvent {
        let event = match self.last {
            None => SeqEvent::First,
            Some(prev) if prev.checked_add(1) == Some(seq) => SeqEvent::Next,
            Some(_) if seq == 1 => SeqEvent::Restart,
            Some(prev) => SeqEvent::Gap {
                missing: seq.saturating_sub(prev).saturating_sub(1),
            },
        };
        self.last = Some(seq);
        event
    }

    /// The last seq seen.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// Counters of one topic, as printed in the recorder's summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TopicStats {
    /// Samples taken from the subscriber.
    pub received: u64,
    /// Sequence discontinuities ([`SeqEvent::Gap`] events).
    pub gaps: u64,
    /// Seqs skipped over all gaps: samples the publisher sent that the recorder never saw
    /// (lost in the transport, e.g. a subscriber queue that overflowed).
    pub missing: u64,
    /// Publisher restarts ([`SeqEvent::Restart`]).
    pub restarts: u64,
    /// Samples received but not written: the writer thread's queue was full.
    pub dropped: u64,
}

/// Streams told apart on the heartbeat topic, where every process publishes with its own
/// numbering: one per [`aerobot_msgs::ProcessId`], ids `>= HEARTBEAT_STREAMS - 1` share the
/// last slot.
pub const HEARTBEAT_STREAMS: usize = 8;

/// Gap and receive counters of every topic. Allocation-free.
#[derive(Debug, Clone, Default)]
pub struct GapCounter {
    trackers: [SeqTracker; TOPIC_COUNT],
    heartbeat: [SeqTracker; HEARTBEAT_STREAMS],
    stats: [TopicStats; TOPIC_COUNT],
}

impl GapCounter {
    /// All counters zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts a received sample of `topic` with `seq`; `stream` tells publishers apart on
    /// topics with several (the heartbeat's process id), 0 elsewhere.
    pub fn observe(&mut self, topic: Topic, stream: usize, seq: u64) -> SeqEvent {
        let tracker = if topic == Topic::Heartbeat {
            &mut self.heartbeat[stream.min(HEARTBEAT_STREAMS - 1)]
        } else {
            &mut self.trackers[topic.index()]
        };
        let event = tracker.observe(seq);
        let stats = &mut self.stats[topic.index()];
        stats.received += 1;
        match event {
            SeqEvent::First | SeqEvent::Next => {}
            SeqEvent::Restart => stats.restarts += 1,
            SeqEvent::Gap { missing } => {
                stats.gaps += 1;
                stats.missing += missing;
            }
        }
        event
    }

    /// Counts `n` samples of `topic` that could not be handed to the writer.
    pub fn dropped(&mut self, topic: Topic, n: u64) {
        self.stats[topic.index()].dropped += n;
    }

    /// The counters, indexed by [`Topic::index`].
    pub fn stats(&self) -> &[TopicStats; TOPIC_COUNT] {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_consecutive_sequence_has_no_gaps() {
        let mut c = GapCounter::new();
        for seq in 5..=1004 {
            c.observe(Topic::Sensor, 0, seq);
        }
        assert_eq!(
            c.stats()[Topic::Sensor.index()],
            TopicStats {
                received: 1000,
                ..TopicStats::default()
            }
        );
    }

    #[test]
    fn skipped_repeated_and_reordered_seqs_are_gaps() {
        let mut t = SeqTracker::new();
        let events: Vec<SeqEvent> = [1, 2, 3, 7, 8, 8, 6, 7, 1, 2, 10]
            .into_iter()
            .map(|s| t.observe(s))
            .collect();
        assert_eq!(
            events,
            [
                SeqEvent::First,
                SeqEvent::Next,
                SeqEvent::Next,
                SeqEvent::Gap { missing: 3 },
                SeqEvent::Next,
                SeqEvent::Gap { missing: 0 },
                SeqEvent::Gap { missing: 0 },
                SeqEvent::Next,
                SeqEvent::Restart,
                SeqEvent::Next,
                SeqEvent::Gap { missing: 7 },
            ]
        );
        assert_eq!(t.last(), Some(10));

        let mut c = GapCounter::new();
        for s in [1, 2, 3, 7, 8, 8, 6, 7, 1, 2, 10] {
            c.observe(Topic::Command, 0, s);
        }
        c.dropped(Topic::Command, 2);
        assert_eq!(
            c.stats()[Topic::Command.index()],
            TopicStats {
                received: 11,
                gaps: 4,
                missing: 10,
                restarts: 1,
                dropped: 2,
            }
        );
        assert_eq!(c.stats()[Topic::Sensor.index()], TopicStats::default());
    }

    #[test]
    fn seq_zero_after_zero_and_overflow_do_not_panic() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(u64::MAX), SeqEvent::First);
        assert_eq!(t.observe(0), SeqEvent::Gap { missing: 0 });
        assert_eq!(t.observe(0), SeqEvent::Gap { missing: 0 });
    }

    #[test]
    fn heartbeats_of_different_processes_are_separate_streams() {
        let mut c = GapCounter::new();
        // Physics (0) and controller (2) interleaved, each consecutive.
        for seq in 1..=50 {
            c.observe(Topic::Heartbeat, 0, seq);
            c.observe(Topic::Heartbeat, 2, seq);
        }
        let s = c.stats()[Topic::Heartbeat.index()];
        assert_eq!((s.received, s.gaps), (100, 0));
        // The same interleaving on a single-publisher topic is full of gaps.
        let mut c = GapCounter::new();
        for seq in 1..=50 {
            c.observe(Topic::Estimate, 0, seq + 100);
            c.observe(Topic::Estimate, 2, seq + 200);
        }
        assert_eq!(c.stats()[Topic::Estimate.index()].gaps, 99);
    }
}
