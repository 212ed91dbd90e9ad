//! The robot's URDF as shipped (`launch/aerobot.urdf`), for tests that load the model: its path
//! (for loaders that read a file and name it in their errors) and its text (for
//! `model_from_str`).

/// Absolute path of `launch/aerobot.urdf`.
pub const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/aerobot.urdf");

/// The text of `launch/aerobot.urdf`, compiled in.
pub const TEXT: &str = include_str!("../../../launch/aerobot.urdf");

#[cfg(test)]
mod tests {
    #[test]
    fn the_path_reads_the_text() {
        let read = std::fs::read_to_string(super::PATH).expect("launch/aerobot.urdf");
        assert_eq!(read, super::TEXT);
    }
}
