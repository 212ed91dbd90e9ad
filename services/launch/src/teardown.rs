//! Ending a run: the orderly shutdown after the physics finished (everyone but the recorder,
//! then the recorder, so it records the last samples), the run's report and CSV export, the
//! cleanup of what killed processes left and the leftover check.

use std::path::PathBuf;
use std::time::Duration;

use aerobot_transport::{Transport, TransportConfig};

use crate::events::Events;
use crate::process::{Process, export_args};
use crate::start::{Injector, LauncherNode, ProcessSet, inject};
use crate::supervise::{Supervised, drain_recorder};
use crate::{LaunchError, Run, RunReport};

/// How long each group gets to exit after SIGTERM before it is SIGKILLed.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);

/// Stops the set in order: the recorder takes what is queued for it ([`drain_recorder`]: a
/// process restarted shortly before the end may have published only since the recorder's last
/// pass, and its samples would go with it), SIGTERM to every process but the recorder, then the
/// launcher's node goes, then SIGTERM to the recorder; finally the live injectors still there
/// are killed.
pub(crate) fn shutdown_in_order(
    set: &mut ProcessSet,
    mut node: LauncherNode,
    injectors: Vec<Injector>,
) {
    let _ = drain_recorder(set, &mut node.watch);
    let (rec, others): (Vec<_>, Vec<_>) = std::mem::take(&mut set.procs)
        .into_iter()
        .partition(|p| p.spec.process == Process::Record);
    set.procs = others;
    set.shutdown(SHUTDOWN_GRACE);
    drop(node);
    set.procs = rec;
    set.shutdown(SHUTDOWN_GRACE);
    for mut inj in injectors {
        let _ = inj.child.kill();
        let _ = inj.child.wait();
    }
}

/// After a run that finished: stops the set ([`shutdown_in_order`]), reads the recorder's and
/// the physics' summaries and exports the recording to CSV if the scenario asks for it.
pub(crate) fn finish(
    run: &Run<'_>,
    set: &mut ProcessSet,
    node: LauncherNode,
    supervised: Supervised,
    events: &mut Events,
) -> Result<RunReport, LaunchError> {
    shutdown_in_order(set, node, supervised.injectors);
    events.log(None, "stopped", "launch", "every process has exited");
    let wall_s = events.start().elapsed().as_secs_f64();
    let paths = &run.paths;
    let recorder_summary = std::fs::read_to_string(paths.recorder_summary()).ok();
    let physics_summary = std::fs::read_to_string(&paths.physics_summary).ok();
    if run.scenario.outputs.csv && paths.recording.exists() {
        inject(
            run,
            Process::Record.binary().as_str(),
            &export_args(&paths.recording, &paths.csv()),
        )?;
        events.log(None, "exported", "launch", "recording exported to CSV");
    }
    Ok(RunReport {
        dir: paths.dir.clone(),
        recording: paths.recording.clone(),
        recorder_summary,
        physics_summary,
        restarts: supervised.restarts,
        wall_s,
    })
}

/// After every process of the run is gone: removes what killed processes left (dead nodes'
/// ports, services, shared memory) and the instance's node counter. Returns the number of dead
/// nodes cleaned.
pub fn cleanup_run(prefix: &str) -> u64 {
    let cfg = TransportConfig::new("launch_cleanup").with_prefix(prefix);
    let cleaned = match Transport::open(&cfg) {
        Ok(t) => {
            // `open` already removed the dead nodes it found; once more for a node that was
            // being removed by another process at that moment.
            t.startup_cleanup().cleaned + t.cleanup_stale().cleaned
        }
        Err(e) => {
            eprintln!("aerobot-launch: cannot open the run's iceoryx2 instance to clean up: {e}");
            0
        }
    };
    if let Err(e) = Transport::remove_instance_segment(&cfg) {
        eprintln!("aerobot-launch: cannot remove the run's iceoryx2 node counter: {e}");
    }
    cleaned
}

/// The run's outcome given the files of its prefix that remain (`left`): a finished run with
/// leftovers fails with [`LaunchError::Leftovers`]; a failed run keeps its own error (the
/// leftovers are only reported on stderr).
pub fn with_leftovers(
    result: Result<RunReport, LaunchError>,
    left: Vec<PathBuf>,
) -> Result<RunReport, LaunchError> {
    match result {
        Ok(report) if left.is_empty() => Ok(report),
        Ok(_) => Err(LaunchError::Leftovers(left)),
        Err(e) => {
            if !left.is_empty() {
                eprintln!("aerobot-launch: files of the run remain after shutdown: {left:?}");
            }
            Err(e)
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn report() -> RunReport {
        RunReport {
            dir: PathBuf::from("r/x"),
            recording: PathBuf::from("r/x/recording.mcap"),
            recorder_summary: None,
            physics_summary: None,
            restarts: 0,
            wall_s: 1.0,
        }
    }

    #[test]
    fn leftovers_fail_a_finished_run_and_do_not_mask_a_failed_one() {
        assert!(with_leftovers(Ok(report()), Vec::new()).is_ok());
        let left = vec![PathBuf::from("/dev/shm/iox2_aerobot_x_1_y")];
        match with_leftovers(Ok(report()), left.clone()) {
            Err(LaunchError::Leftovers(l)) => assert_eq!(l, left),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            with_leftovers(Err(LaunchError::Interrupted), left),
            Err(LaunchError::Interrupted)
        ));
    }
}
