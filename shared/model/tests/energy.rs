#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::{Data, crba, forward_kinematics_with_velocity};
use common::*;
use nalgebra::DVector;

#[test]
fn kinetic_energy_matches_the_sum_of_link_energies() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(50);
    for _ in 0..100 {
        let (q, v) = random_state(&mut r, &model);
        let m = crba(&model, &mut data, &q).clone();
        let vv = DVector::from_column_slice(&v);
        let ke_matrix = 0.5 * vv.dot(&(&m * &vv));
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        let mut ke_links = 0.0;
        for (k, frame) in model.frames.iter().enumerate() {
            let Some(b) = frame.body else { continue };
            let c = data.o_m_f[k].act(frame.inertia.com);
            let vel = data.v[b].linear_at(c);
            ke_links += 0.5 * frame.inertia.mass * vel.norm_squared()
                + 0.5 * frame.inertia.i_com * data.v[b].w.powi(2);
        }
        assert!(
            (ke_matrix - ke_links).abs() < 1e-10 * ke_links.max(1.0),
            "{ke_matrix} vs {ke_links}"
        );
    }
}
