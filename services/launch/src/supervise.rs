//! Supervising a started run until the physics ends it: faults and live pushes at their
//! times, live injectors reaped, restarts by policy, the physics' death and who noticed it,
//! the run's time limit. The decisions are plain functions ([`should_restart`],
//! [`action_due`], [`run_timeout`], [`physics_loss_notice`], [`describe_heartbeat`]); the loop
//! ([`supervise`]) only applies them to the process set.

use std::process::ExitStatus;
use std::time::{Duration, Instant};

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState};
use aerobot_transport::Subscriber;

use crate::events::Events;
use crate::process::{Process, push_args};
use crate::scenario::{Clock, KillTarget, RestartPolicy, Scenario};
use crate::start::{Injector, LauncherNode, ProcessSet, spawn, start_injector, with_rt};
use crate::{FAILURE_GRACE, LaunchError, PHYSICS_LOSS_GRACE, Run, interrupted, io};

/// Period of the supervision loop.
const POLL: Duration = Duration::from_millis(2);
/// Longest wait, after a process died, for the recorder to take what the dead process
/// published before its iceoryx2 resources are removed ([`Supervisor::let_the_recorder_drain`];
/// it answers within a few ms; 300 ms is three of its longest sleeps).
const RECORDER_DRAIN_WAIT: Duration = Duration::from_millis(300);
/// After a live injector has sent, how long before it is killed (the paused physics takes
/// disturbance requests every 2 ms, so the request is in before its publisher dies).
const INJECTOR_SETTLE: Duration = Duration::from_millis(30);

/// The newest heartbeat of every process, and the newest simulated time any of them reported.
pub(crate) struct Watch {
    pub sub: Subscriber<Heartbeat>,
    last: [Option<(Heartbeat, Instant)>; ProcessId::ALL.len()],
    sim_ns: u64,
}

impl Watch {
    /// Follows the heartbeats of `sub`.
    pub fn new(sub: Subscriber<Heartbeat>) -> Self {
        Watch {
            sub,
            last: [None; ProcessId::ALL.len()],
            sim_ns: 0,
        }
    }

    /// Takes every queued heartbeat.
    pub fn drain(&mut self) {
        while let Ok(Some(hb)) = self.sub.try_receive() {
            self.sim_ns = self.sim_ns.max(hb.header.sim_time_ns);
            if let Some(slot) = self.last.get_mut(hb.process as usize) {
                *slot = Some((hb, Instant::now()));
            }
        }
    }

    /// The newest simulated time (s).
    pub fn sim_s(&self) -> f64 {
        self.sim_ns as f64 * 1e-9
    }

    /// `process`'s newest heartbeat.
    pub fn last_heartbeat(&self, process: Process) -> Option<&Heartbeat> {
        self.last[process.id() as usize].as_ref().map(|(hb, _)| hb)
    }

    /// [`describe_heartbeat`] of `process`'s newest heartbeat, or "".
    pub fn last_sign(&self, process: Process) -> String {
        match &self.last[process.id() as usize] {
            None => String::new(),
            Some((hb, at)) => describe_heartbeat(hb, at.elapsed().as_secs_f64()),
        }
    }
}

/// ", last heartbeat #7 at 1.200 s simulated, 0.080 s ago (Running)".
pub fn describe_heartbeat(hb: &Heartbeat, ago_s: f64) -> String {
    format!(
        ", last heartbeat #{} at {:.3} s simulated, {:.3} s ago ({:?})",
        hb.header.seq,
        hb.header.sim_time_ns as f64 * 1e-9,
        ago_s,
        ProcessState::try_from(hb.state).unwrap_or_default()
    )
}

/// Whether a process that exited with `status_success` after `restarts` restarts is started
/// again: only under [`RestartPolicy::OnFailure`], only after a failure (signal or non-zero
/// exit), at most `max_restarts` times.
pub fn should_restart(
    policy: RestartPolicy,
    status_success: bool,
    restarts: u32,
    max_restarts: u32,
) -> bool {
    policy == RestartPolicy::OnFailure && !status_success && restarts < max_restarts
}

/// Whether the action at `t` is due: in lockstep once the physics has paused there
/// (`paused`), in realtime once `elapsed_s` of wall time since `go` reach `t`.
pub fn action_due(clock: Clock, paused: bool, elapsed_s: f64, t: f64) -> bool {
    match clock {
        Clock::Lockstep => paused,
        Clock::Realtime => elapsed_s >= t,
    }
}

/// The run's wall-time limit (s) when `--timeout` is not given: lockstep 120 s + 20 × the
/// simulated duration, realtime 30 s + 2 ×.
pub fn run_timeout(clock: Clock, duration: f64) -> f64 {
    match clock {
        Clock::Lockstep => 120.0 + 20.0 * duration,
        Clock::Realtime => 30.0 + 2.0 * duration,
    }
}

/// The process whose `Stopping` heartbeat `hb` says it noticed the physics' death (the
/// estimator or the controller), if it is one.
pub fn physics_loss_notice(hb: &Heartbeat) -> Option<Process> {
    let who = match ProcessId::try_from(hb.process) {
        Ok(ProcessId::Estimator) => Process::Estimator,
        Ok(ProcessId::Controller) => Process::Controller,
        _ => return None,
    };
    (hb.state == u32::from(ProcessState::Stopping)).then_some(who)
}

/// What supervision leaves for the teardown once the physics finished its duration.
pub(crate) struct Supervised {
    /// Live injectors still to reap.
    pub injectors: Vec<Injector>,
    /// Restarts over all processes.
    pub restarts: u32,
}

struct Supervisor<'r, 's> {
    run: &'r Run<'r>,
    set: &'s mut ProcessSet,
    node: &'s mut LauncherNode,
    events: &'s mut Events,
    action_times: Vec<f64>,
    next_action: usize,
    injectors: Vec<Injector>,
    restarts: u32,
    go: Instant,
}

/// Supervises the started run until the physics exits: `Ok` when it finished its duration
/// (exit 0), an error naming the process otherwise (a death without restart, the physics'
/// death, a failed injector, the time limit, Ctrl-C).
pub(crate) fn supervise(
    run: &Run<'_>,
    set: &mut ProcessSet,
    node: &mut LauncherNode,
    events: &mut Events,
    go: Instant,
) -> Result<Supervised, LaunchError> {
    let scenario: &Scenario = run.scenario;
    let start = events.start();
    let timeout = run
        .opts
        .timeout
        .unwrap_or(run_timeout(scenario.clock, scenario.duration));
    let mut s = Supervisor {
        run,
        set,
        node,
        events,
        action_times: scenario.action_times(),
        next_action: 0,
        injectors: Vec::new(),
        restarts: 0,
        go,
    };
    loop {
        if interrupted() {
            return Err(LaunchError::Interrupted);
        }
        s.node.watch.drain();
        s.act_if_due()?;
        s.reap_injectors()?;
        s.report_restarted_ready();
        // The physics: its end is the run's end.
        if let Some(status) = s.physics_exit() {
            if status.success() {
                break;
            }
            return Err(s.physics_lost(status));
        }
        if let Some((i, status)) = s.set.exited(Some(Process::Physics)) {
            s.restart_or_fail(i, status)?;
            continue;
        }
        if start.elapsed().as_secs_f64() > timeout {
            return Err(LaunchError::Timeout(timeout));
        }
        std::thread::sleep(POLL);
    }
    Ok(Supervised {
        injectors: s.injectors,
        restarts: s.restarts,
    })
}

impl Supervisor<'_, '_> {
    /// Faults and live pushes due now: live injectors started, kills sent, then (lockstep)
    /// the physics resumed.
    fn act_if_due(&mut self) -> Result<(), LaunchError> {
        let Some(&t) = self.action_times.get(self.next_action) else {
            return Ok(());
        };
        let scenario = self.run.scenario;
        let paused = scenario.clock == Clock::Lockstep
            && self.run.paths.paused_file(self.next_action).exists();
        if !action_due(scenario.clock, paused, self.go.elapsed().as_secs_f64(), t) {
            return Ok(());
        }
        for (i, p) in scenario.push.iter().enumerate() {
            if p.live && p.at == t {
                let child = start_injector(self.run, &push_args(p, i + 1, &self.run.urdf))?;
                self.events.log(
                    Some(t),
                    "push sent",
                    "disturb",
                    &format!("pid {}, fx {} N, {} s", child.id(), p.fx, p.duration),
                );
                self.injectors.push(Injector {
                    at: t,
                    child,
                    killed: false,
                });
            }
        }
        for k in scenario.kill.iter().filter(|k| k.at == t) {
            match k.target() {
                Some(KillTarget::Injector) => {
                    std::thread::sleep(INJECTOR_SETTLE);
                    for inj in self.injectors.iter_mut().filter(|i| i.at == t && !i.killed) {
                        sigkill(inj.child.id());
                        inj.killed = true;
                        self.events.log(
                            Some(t),
                            "killed",
                            "disturb",
                            &format!("SIGKILL to pid {} while it lingers", inj.child.id()),
                        );
                    }
                }
                Some(KillTarget::Process(process)) => {
                    if let Some(p) = self.set.get(process) {
                        sigkill(p.child.id());
                        self.events.log(
                            Some(t),
                            "killed",
                            process.name(),
                            &format!("SIGKILL to pid {}", p.child.id()),
                        );
                    }
                }
                // Rejected when the scenario was loaded.
                None => {}
            }
        }
        // Simulated time is at least `t` now (heartbeats lag behind).
        let watch = &mut self.node.watch;
        watch.sim_ns = watch.sim_ns.max((t * 1e9).round() as u64);
        if scenario.clock == Clock::Lockstep {
            let resume = self.run.paths.resume_file(self.next_action);
            std::fs::write(&resume, b"resume\n").map_err(io(&resume))?;
        }
        self.next_action += 1;
        Ok(())
    }

    /// Live injectors that exited: a killed one is expected to die, others must succeed.
    fn reap_injectors(&mut self) -> Result<(), LaunchError> {
        let mut k = 0;
        while k < self.injectors.len() {
            match self.injectors[k].child.try_wait() {
                Ok(Some(status)) => {
                    let inj = self.injectors.swap_remove(k);
                    if !inj.killed && !status.success() {
                        return Err(LaunchError::Inject {
                            tool: "aerobot-disturb".into(),
                            status: status.to_string(),
                            stderr: String::new(),
                        });
                    }
                }
                _ => k += 1,
            }
        }
        Ok(())
    }

    /// Restarted processes becoming ready.
    fn report_restarted_ready(&mut self) {
        for p in self.set.procs.iter_mut() {
            if let Some(r) = &p.ready
                && r.exists()
            {
                self.events.log(
                    Some(self.node.watch.sim_s()),
                    "ready",
                    p.spec.process.name(),
                    "after restart",
                );
                p.ready = None;
            }
        }
    }

    /// The physics' exit status, once it has exited.
    fn physics_exit(&mut self) -> Option<ExitStatus> {
        let p = self.set.get(Process::Physics)?;
        p.child.try_wait().ok().flatten()
    }

    /// The physics died: gives the estimator and controller [`PHYSICS_LOSS_GRACE`] to notice
    /// (their `Stopping` heartbeat) and exit, logs who did and when, and returns the error
    /// that ends the run.
    fn physics_lost(&mut self, status: ExitStatus) -> LaunchError {
        let log = self
            .set
            .get(Process::Physics)
            .map(|p| p.log.clone())
            .unwrap_or_default();
        self.events.log(
            Some(self.node.watch.sim_s()),
            "died",
            Process::Physics.name(),
            &format!("{status}"),
        );
        let died = Instant::now();
        // Who notices, and how fast: the `Stopping` heartbeat each sends when it sees the
        // physics' node dead, then its exit.
        let mut pending: Vec<Process> = [Process::Estimator, Process::Controller]
            .into_iter()
            .filter(|&p| self.set.get(p).is_some())
            .collect();
        let mut noticed: Vec<Process> = Vec::new();
        while !pending.is_empty() && died.elapsed() < PHYSICS_LOSS_GRACE {
            while let Ok(Some(hb)) = self.node.watch.sub.try_receive() {
                if let Some(who) = physics_loss_notice(&hb)
                    && !noticed.contains(&who)
                {
                    noticed.push(who);
                    self.events.log(
                        None,
                        "noticed physics loss",
                        who.name(),
                        &format!(
                            "reported {:.1} ms after the physics died",
                            died.elapsed().as_secs_f64() * 1e3
                        ),
                    );
                }
            }
            let (set, events) = (&mut *self.set, &mut *self.events);
            pending.retain(|&process| {
                let Some(p) = set.get(process) else {
                    return false;
                };
                match p.child.try_wait() {
                    Ok(Some(st)) => {
                        events.log(
                            None,
                            "exited after physics loss",
                            process.name(),
                            &format!(
                                "{:.1} ms after the physics died, {st}",
                                died.elapsed().as_secs_f64() * 1e3
                            ),
                        );
                        false
                    }
                    _ => true,
                }
            });
            std::thread::sleep(Duration::from_millis(1));
        }
        for process in pending {
            self.events.log(
                None,
                "still running",
                process.name(),
                "after the physics died",
            );
        }
        LaunchError::Died {
            process: Process::Physics.name().into(),
            status: status.to_string(),
            last_sign: String::new(),
            log,
        }
    }

    /// A process other than the physics exited with `status`: restarts it if its policy
    /// allows ([`should_restart`]; its dead node's iceoryx2 resources removed first), else
    /// ends the run after [`FAILURE_GRACE`].
    fn restart_or_fail(&mut self, i: usize, status: ExitStatus) -> Result<(), LaunchError> {
        let run = self.run;
        let process = self.set.procs[i].spec.process;
        let sim_s = self.node.watch.sim_s();
        let last_sign = self.node.watch.last_sign(process);
        self.events.log(
            Some(sim_s),
            "died",
            process.name(),
            &format!("{status}{last_sign}"),
        );
        let policy = run.scenario.restart.policy(process);
        let max_restarts = run.scenario.restart.max_restarts;
        let p = &mut self.set.procs[i];
        if !should_restart(policy, status.success(), p.restarts, max_restarts) {
            let log = p.log.clone();
            std::thread::sleep(FAILURE_GRACE);
            return Err(LaunchError::Died {
                process: process.name().to_string(),
                status: status.to_string(),
                last_sign,
                log,
            });
        }
        if process != Process::Record {
            self.let_the_recorder_drain(sim_s, process);
        }
        let report = self.node.transport.cleanup_stale();
        self.events.log(
            Some(sim_s),
            "cleaned",
            process.name(),
            &format!(
                "stale iceoryx2 resources of {} dead node(s) removed ({} failed)",
                report.cleaned, report.failed
            ),
        );
        let p = &mut self.set.procs[i];
        p.restarts += 1;
        self.restarts += 1;
        let mut args = process.restart_args(run.scenario, &run.paths, &run.urdf, p.restarts);
        if process == Process::Record {
            args.extend(crate::describe::record_extra_args(run));
        }
        let spec = with_rt(run, process, args);
        let ready_file = run.paths.ready_file(process);
        let _ = std::fs::remove_file(&ready_file);
        let (child, log) = spawn(run, &spec, true)?;
        self.events.log(
            Some(sim_s),
            "restarted",
            process.name(),
            &format!(
                "pid {} (restart {} of at most {max_restarts})",
                child.id(),
                p.restarts,
            ),
        );
        p.child = child;
        p.log = log;
        p.ready = Some(ready_file);
        Ok(())
    }
}

impl Supervisor<'_, '_> {
    /// Before the dead `process`'s iceoryx2 resources are removed, lets the running recorder
    /// take the samples it published that nobody has read yet ([`drain_recorder`]): a sample of
    /// a removed publisher that the recorder never took is lost, and the recorder sleeps
    /// 20–100 ms between passes, so a killed process's last samples would be missing from the
    /// recording, silently. Logs a `drained` event.
    fn let_the_recorder_drain(&mut self, sim_s: f64, process: Process) {
        let detail = match drain_recorder(&mut self.set, &mut self.node.watch) {
            None => return,
            Some(Ok(ms)) => format!("the recorder took what it had published ({ms:.1} ms)"),
            Some(Err(ms)) => format!(
                "the recorder did not answer within {ms:.0} ms: the last samples may be missing from the recording"
            ),
        };
        self.events
            .log(Some(sim_s), "drained", process.name(), &detail);
    }
}

/// Asks the running recorder to take every sample queued for it now, and waits for its answer:
/// a drain request (`SIGUSR1`, see `aerobot_recorder::block_drain_requests`), answered by a
/// recorder heartbeat whose `header.source_seq` (requests answered by a pass that began after
/// them) goes up; at most [`RECORDER_DRAIN_WAIT`]. Once the recorder has taken a publisher's
/// samples it can read the rest of them after that publisher is gone (killed, or exited at the
/// end of the run); before, they are lost with it. `None`: no recorder running; `Ok(ms)`
/// answered after `ms`, `Err(ms)` not within the wait.
pub(crate) fn drain_recorder(set: &mut ProcessSet, watch: &mut Watch) -> Option<Result<f64, f64>> {
    let p = set
        .procs
        .iter_mut()
        .find(|p| p.spec.process == Process::Record && p.ready.is_none())?;
    if !matches!(p.child.try_wait(), Ok(None)) {
        return None;
    }
    let pid = p.child.id();
    watch.drain();
    // Requests answered so far. A ready recorder whose heartbeat the launcher has not seen yet
    // (its first beats came before the launcher's subscriber, and it beats every 100 ms) has
    // answered none from this launcher, which only asks after a beat: 0. SIGUSR1 is blocked in
    // the recorder from its first instruction, so an early request waits for its handler.
    let answered = watch
        .last_heartbeat(Process::Record)
        .map_or(0, |hb| hb.header.source_seq);
    let start = Instant::now();
    // SAFETY: kill(2) on our own child's pid; the recorder handles SIGUSR1.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGUSR1) };
    loop {
        watch.drain();
        let now = watch
            .last_heartbeat(Process::Record)
            .map_or(answered, |hb| hb.header.source_seq);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if now > answered {
            return Some(Ok(ms));
        }
        if start.elapsed() >= RECORDER_DRAIN_WAIT {
            return Some(Err(ms));
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// Sends SIGKILL to `pid` (a child of ours).
pub(crate) fn sigkill(pid: u32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerobot_msgs::Header;

    fn heartbeat(process: ProcessId, state: ProcessState) -> Heartbeat {
        Heartbeat {
            header: Header {
                seq: 7,
                sim_time_ns: 1_200_000_000,
                ..Header::default()
            },
            process: process.into(),
            state: state.into(),
        }
    }

    #[test]
    fn only_failures_under_on_failure_are_restarted_up_to_the_limit() {
        use RestartPolicy::{Never, OnFailure};
        assert!(should_restart(OnFailure, false, 0, 3));
        assert!(should_restart(OnFailure, false, 2, 3));
        assert!(!should_restart(OnFailure, false, 3, 3), "limit reached");
        assert!(
            !should_restart(OnFailure, true, 0, 3),
            "exit 0 ends the run"
        );
        assert!(!should_restart(Never, false, 0, 3));
    }

    #[test]
    fn actions_are_due_on_the_pause_in_lockstep_and_on_wall_time_in_realtime() {
        assert!(action_due(Clock::Lockstep, true, 0.0, 2.0));
        assert!(
            !action_due(Clock::Lockstep, false, 5.0, 2.0),
            "wall time ignored"
        );
        assert!(action_due(Clock::Realtime, false, 2.0, 2.0));
        assert!(
            !action_due(Clock::Realtime, true, 1.9, 2.0),
            "pause files ignored"
        );
    }

    #[test]
    fn the_default_time_limit_grows_with_the_duration() {
        assert_eq!(run_timeout(Clock::Lockstep, 6.5), 250.0);
        assert_eq!(run_timeout(Clock::Realtime, 6.5), 43.0);
    }

    #[test]
    fn a_stopping_heartbeat_of_the_estimator_or_controller_is_a_notice() {
        assert_eq!(
            physics_loss_notice(&heartbeat(ProcessId::Estimator, ProcessState::Stopping)),
            Some(Process::Estimator)
        );
        assert_eq!(
            physics_loss_notice(&heartbeat(ProcessId::Controller, ProcessState::Stopping)),
            Some(Process::Controller)
        );
        assert_eq!(
            physics_loss_notice(&heartbeat(ProcessId::Controller, ProcessState::Running)),
            None
        );
        assert_eq!(
            physics_loss_notice(&heartbeat(ProcessId::Recorder, ProcessState::Stopping)),
            None
        );
    }

    #[test]
    fn a_heartbeat_is_described_with_its_seq_time_and_state() {
        assert_eq!(
            describe_heartbeat(
                &heartbeat(ProcessId::Estimator, ProcessState::Running),
                0.08
            ),
            ", last heartbeat #7 at 1.200 s simulated, 0.080 s ago (Running)"
        );
    }
}
