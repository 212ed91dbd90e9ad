//! The disturbances being applied: a small fixed-capacity table, filled from
//! [`aerobot_msgs::Disturbance`] requests and turned into [`aerobot_sim::ExternalForce`]s each
//! step. Allocation-free.

use aerobot_msgs::{Disturbance, DisturbanceError, LINK_NAME_LEN, StartMode};
use aerobot_sim::{ExternalForce, Simulator};
use core::fmt;

/// Most disturbances pending or acting at once.
pub const MAX_DISTURBANCES: usize = 8;

/// A URDF link name as it came on the wire (NUL-padded bytes), for error messages.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct LinkName(pub [u8; LINK_NAME_LEN]);

impl fmt::Display for LinkName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let len = self.0.iter().position(|&b| b == 0).unwrap_or(LINK_NAME_LEN);
        match core::str::from_utf8(&self.0[..len]) {
            Ok(s) => f.write_str(s),
            Err(_) => write!(f, "{:?}", &self.0[..len]),
        }
    }
}

impl fmt::Debug for LinkName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{self}\"")
    }
}

/// Why a disturbance request was refused. The request is dropped and counted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DisturbanceReject {
    /// The request fails [`Disturbance::validate`].
    #[error("disturbance {id}: {source}")]
    Invalid {
        /// Request id.
        id: u32,
        /// What is wrong.
        source: DisturbanceError,
    },
    /// `id` 0 is reserved for "no disturbance" in [`aerobot_msgs::AppliedDisturbance::id`].
    #[error("disturbance id 0 is reserved; expected an id >= 1")]
    ReservedId,
    /// The link is not a link of the model.
    #[error("disturbance {id}: link '{link}' is not a link of the robot model")]
    UnknownLink {
        /// Request id.
        id: u32,
        /// The link name given.
        link: LinkName,
    },
    /// An `AtSimTime` request whose window ended before it arrived.
    #[error("disturbance {id}: its window ends at sim time {end_ns} ns, before now ({now_ns} ns)")]
    Expired {
        /// Request id.
        id: u32,
        /// End of its window, ns.
        end_ns: u64,
        /// Sim time at receipt, ns.
        now_ns: u64,
    },
    /// The table is full.
    #[error("disturbance {id}: {capacity} disturbances are already pending or acting")]
    Full {
        /// Request id.
        id: u32,
        /// [`MAX_DISTURBANCES`].
        capacity: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    request: Disturbance,
    frame: usize,
    start_ns: u64,
    end_ns: u64,
}

/// Pending and acting disturbances, in arrival order.
#[derive(Debug, Clone)]
pub struct DisturbanceTable {
    entries: [Option<Entry>; MAX_DISTURBANCES],
}

impl Default for DisturbanceTable {
    fn default() -> Self {
        Self {
            entries: [None; MAX_DISTURBANCES],
        }
    }
}

impl DisturbanceTable {
    /// Accepts `request` received at sim time `now_ns`: checks it, resolves its link to a
    /// model frame and schedules its window — `[start_ns, start_ns + duration)` for
    /// [`StartMode::AtSimTime`], `[now + start_ns, …)` for [`StartMode::AfterReceipt`].
    pub fn accept(
        &mut self,
        request: &Disturbance,
        now_ns: u64,
        sim: &Simulator,
    ) -> Result<(), DisturbanceReject> {
        let id = request.id;
        request
            .validate()
            .map_err(|source| DisturbanceReject::Invalid { id, source })?;
        if id == 0 {
            return Err(DisturbanceReject::ReservedId);
        }
        let frame = request
            .link_name()
            .ok()
            .and_then(|name| sim.frame_id(name))
            .filter(|&f| sim.model().frames[f].body.is_some())
            .ok_or(DisturbanceReject::UnknownLink {
                id,
                link: LinkName(request.link),
            })?;
        // Checked by `validate`.
        let start_ns = match request.start_mode().unwrap_or_default() {
            StartMode::AtSimTime => request.start_ns,
            StartMode::AfterReceipt => now_ns.saturating_add(request.start_ns),
        };
        let end_ns = start_ns.saturating_add(request.duration_ns);
        if end_ns <= now_ns {
            return Err(DisturbanceReject::Expired { id, end_ns, now_ns });
        }
        let slot =
            self.entries
                .iter_mut()
                .find(|e| e.is_none())
                .ok_or(DisturbanceReject::Full {
                    id,
                    capacity: MAX_DISTURBANCES,
                })?;
        *slot = Some(Entry {
            request: *request,
            frame,
            start_ns,
            end_ns,
        });
        Ok(())
    }

    /// The forces acting over the step that starts at sim time `t_ns` (each evaluated at
    /// `t_ns`, held over the step), written to the front of `out`. Returns how many, and the id
    /// of the first (0 if none). Drops the disturbances whose window has ended.
    pub fn forces_at(
        &mut self,
        t_ns: u64,
        out: &mut [ExternalForce; MAX_DISTURBANCES],
    ) -> (usize, u32) {
        let (mut n, mut first_id) = (0, 0);
        for slot in self.entries.iter_mut() {
            let Some(e) = slot else { continue };
            if t_ns >= e.end_ns {
                *slot = None;
                continue;
            }
            if t_ns < e.start_ns {
                continue;
            }
            let force = e.request.force_at((t_ns - e.start_ns) as f64 * 1e-9);
            out[n] = ExternalForce {
                frame: e.frame,
                point: e.request.point,
                force,
            };
            if n == 0 {
                first_id = e.request.id;
            }
            n += 1;
        }
        (n, first_id)
    }

    /// Disturbances pending or acting.
    pub fn len(&self) -> usize {
        self.entries.iter().flatten().count()
    }

    /// No disturbance pending or acting.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_msgs::DisturbanceProfile;
    use aerobot_sim::SimConfig;

    fn simulator() -> Simulator {
        let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
        let (model, contacts) = aerobot_process::load_aerobot(&path).unwrap();
        let mut data = aerobot_model::Data::new(&model);
        let q = aerobot_model::aerobot::sitting_pose(&model, &contacts, &mut data).unwrap();
        Simulator::new(model, contacts, SimConfig::default(), &q).unwrap()
    }

    fn request(id: u32, link: &str, start: StartMode, start_ns: u64) -> Disturbance {
        let mut d = Disturbance {
            id,
            profile: DisturbanceProfile::Step.into(),
            point: [0.0, 0.1],
            force: [30.0, -5.0],
            start: start.into(),
            start_ns,
            duration_ns: 3_000_000,
            ..Default::default()
        };
        d.set_link_name(link).unwrap();
        d
    }

    #[test]
    fn schedules_applies_and_expires() {
        let sim = simulator();
        let mut table = DisturbanceTable::default();
        let mut out = [ExternalForce::default(); MAX_DISTURBANCES];
        // At sim time 2 ms; receipt at 1 ms.
        table
            .accept(
                &request(4, "torso", StartMode::AtSimTime, 2_000_000),
                1_000_000,
                &sim,
            )
            .unwrap();
        // 1 ms after receipt at 1 ms.
        table
            .accept(
                &request(5, "thigh", StartMode::AfterReceipt, 1_000_000),
                1_000_000,
                &sim,
            )
            .unwrap();
        assert_eq!(table.len(), 2);
        assert_eq!(table.forces_at(1_000_000, &mut out), (0, 0));
        let (n, id) = table.forces_at(2_000_000, &mut out);
        assert_eq!((n, id), (2, 4));
        assert_eq!(out[0].frame, sim.frame_id("torso").unwrap());
        assert_eq!(out[1].frame, sim.frame_id("thigh").unwrap());
        assert_eq!(out[0].force, [30.0, -5.0]);
        assert_eq!(out[0].point, [0.0, 0.1]);
        // Window [2, 5) ms: the last step it acts in starts at 4 ms.
        assert_eq!(table.forces_at(4_000_000, &mut out).0, 2);
        assert_eq!(table.forces_at(5_000_000, &mut out).0, 0);
        assert!(table.is_empty());
    }

    #[test]
    fn rejects_unknown_links_expired_windows_and_overflow() {
        let sim = simulator();
        let mut table = DisturbanceTable::default();
        let err = table
            .accept(&request(9, "tail", StartMode::AtSimTime, 0), 0, &sim)
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "disturbance 9: link 'tail' is not a link of the robot model"
        );
        let err = table
            .accept(
                &request(3, "torso", StartMode::AtSimTime, 0),
                3_000_000,
                &sim,
            )
            .unwrap_err();
        assert!(
            matches!(err, DisturbanceReject::Expired { id: 3, .. }),
            "{err}"
        );
        assert_eq!(
            table.accept(&request(0, "torso", StartMode::AtSimTime, 0), 0, &sim),
            Err(DisturbanceReject::ReservedId)
        );
        let mut bad = request(2, "torso", StartMode::AtSimTime, 0);
        bad.duration_ns = 0;
        assert!(matches!(
            table.accept(&bad, 0, &sim),
            Err(DisturbanceReject::Invalid { id: 2, .. })
        ));
        for i in 0..MAX_DISTURBANCES as u32 {
            table
                .accept(
                    &request(i + 1, "torso", StartMode::AfterReceipt, 0),
                    0,
                    &sim,
                )
                .unwrap();
        }
        assert!(matches!(
            table.accept(&request(99, "torso", StartMode::AfterReceipt, 0), 0, &sim),
            Err(DisturbanceReject::Full { id: 99, .. })
        ));
    }
}
