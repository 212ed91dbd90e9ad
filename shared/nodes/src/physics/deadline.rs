//! The realtime physics' rule for the commands it finds once per tick (`--wait timed`): at
//! tick k+1 it takes the commands queued since sample k. Those published by sample k's
//! deadline (its tick plus the command timeout, judged by `header.wall_ns`), in queue order
//! and before any later one, answer sample k and are offered before the step; the rest are
//! late, offered after it, as the blocking loop takes a command that missed its deadline.
//! Shared by `aerobot-physics` and the latency benchmark's floor, so both apply one rule.

use aerobot_msgs::ActuatorCommand;

/// Sorts one tick's commands into on time and late ([module docs](self)). The late ones are
/// kept in a buffer sized once.
#[derive(Debug, Clone)]
pub struct DeadlineSort {
    late: Vec<ActuatorCommand>,
}

impl DeadlineSort {
    /// For ticks of at most `capacity` commands (a subscriber queue's worth).
    pub fn with_capacity(capacity: usize) -> DeadlineSort {
        DeadlineSort {
            late: Vec::with_capacity(capacity),
        }
    }

    /// Starts a tick: forgets the last tick's late commands.
    pub fn begin(&mut self) {
        self.late.clear();
    }

    /// `true`: `cmd` answers in time, offer it now, before the step. `false`: it was
    /// published after `deadline_ns`, or after a late one; it is kept for [`Self::late`].
    /// Past the capacity a late command is dropped (the queue it came from holds no more).
    pub fn on_time(&mut self, cmd: &ActuatorCommand, deadline_ns: u64) -> bool {
        if cmd.header.wall_ns <= deadline_ns && self.late.is_empty() {
            return true;
        }
        if self.late.len() < self.late.capacity() {
            self.late.push(*cmd);
        }
        false
    }

    /// This tick's late commands, in queue order: offer them after the step.
    pub fn late(&self) -> &[ActuatorCommand] {
        &self.late
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerobot_msgs::Header;

    fn cmd(seq: u64, wall_ns: u64) -> ActuatorCommand {
        ActuatorCommand {
            header: Header {
                seq,
                wall_ns,
                ..Header::default()
            },
            ..ActuatorCommand::default()
        }
    }

    #[test]
    fn commands_after_the_deadline_and_after_a_late_one_wait_for_the_step() {
        let mut d = DeadlineSort::with_capacity(3);
        d.begin();
        assert!(d.on_time(&cmd(1, 100), 800));
        assert!(d.on_time(&cmd(2, 800), 800), "at the deadline is in time");
        assert!(!d.on_time(&cmd(3, 801), 800));
        // Stamped in time but queued after a late one: order is kept, so it is late too.
        assert!(!d.on_time(&cmd(4, 700), 800));
        assert_eq!(
            d.late().iter().map(|c| c.header.seq).collect::<Vec<_>>(),
            [3, 4]
        );
        d.begin();
        assert!(d.late().is_empty());
        assert!(d.on_time(&cmd(5, 100), 800), "a new tick starts in time");
        // Beyond the capacity late commands are dropped, never reallocated.
        for k in 0..5 {
            assert!(!d.on_time(&cmd(10 + k, 900), 800));
        }
        assert_eq!(d.late().len(), 3);
        assert_eq!(d.late.capacity(), 3);
    }
}
