//! [`HipKinematics`]: hip position and absolute torso angle by forward kinematics.

use aerobot_model::aerobot::{HIP_FRAME, NQ, check_layout};
use aerobot_model::{Data, Model, forward_kinematics};
use std::f64::consts::{PI, TAU};

use crate::AnalysisError;

/// Forward kinematics of the hip (the torso joint origin, frame [`HIP_FRAME`]) with its own
/// preallocated [`Data`]: [`Self::hip`] does not allocate.
#[derive(Debug, Clone)]
pub struct HipKinematics<'m> {
    model: &'m Model,
    data: Data,
    hip_frame: usize,
}

/// Wraps an angle into `(-π, π]` (rad).
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

impl<'m> HipKinematics<'m> {
    /// For `model`, which must have Aerobot's layout ([`check_layout`]) and a frame
    /// [`HIP_FRAME`].
    pub fn new(model: &'m Model) -> Result<Self, AnalysisError> {
        check_layout(model)?;
        let hip_frame = model
            .frame_id(HIP_FRAME)
            .ok_or(AnalysisError::MissingFrame {
                frame: HIP_FRAME,
                purpose: "whose origin is the hip (torso joint)",
            })?;
        Ok(HipKinematics {
            model,
            data: Data::new(model),
            hip_frame,
        })
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Hip position `[x, z]` in the world (m) and the torso's absolute angle about +y (rad,
    /// wrapped into `(-π, π]`; 0 = upright, positive = leaning forward) at configuration `q`
    /// (`[NQ]`, m / rad).
    pub fn hip(&mut self, q: &[f64; NQ]) -> ([f64; 2], f64) {
        forward_kinematics(self.model, &mut self.data, q);
        let f = &self.data.o_m_f[self.hip_frame];
        ([f.translation.x, f.translation.y], wrap_angle(f.angle))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_the_half_open_interval() {
        assert!((wrap_angle(0.3) - 0.3).abs() < 1e-15);
        assert!((wrap_angle(-0.3) + 0.3).abs() < 1e-15);
        assert!((wrap_angle(TAU + 0.2) - 0.2).abs() < 1e-12);
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
    }
}
