//! The "Plants" section of the results README (issue 19): the experiments of `DIR/` (the ideal
//! plant) beside those of every `DIR/plant-<name>/` (`launch/run.sh --plant <name>`), one column
//! per plant ([`aerobot_analysis::plants_table`]).

use crate::report::SUMMARY_FILE;
use crate::table::TableError;
use aerobot_analysis::{Experiment, plants_table};
use std::path::Path;

/// Prefix of a plant's results folder inside the results folder.
pub const PLANT_DIR_PREFIX: &str = "plant-";

/// The experiments of every `dir/*/summary.json`, in folder-name order.
pub(crate) fn read_experiments(dir: &Path) -> Result<Vec<Experiment>, TableError> {
    let read_dir = |source| TableError::ReadDir {
        path: dir.to_path_buf(),
        source,
    };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_dir)? {
        let summary = entry.map_err(read_dir)?.path().join(SUMMARY_FILE);
        if summary.is_file() {
            files.push(summary);
        }
    }
    files.sort();
    let mut out = Vec::with_capacity(files.len());
    for path in files {
        let text = std::fs::read_to_string(&path).map_err(|source| TableError::Read {
            path: path.clone(),
            source,
        })?;
        out.push(
            serde_json::from_str(&text).map_err(|source| TableError::Parse {
                path: path.clone(),
                source,
            })?,
        );
    }
    Ok(out)
}

/// The section, if `dir` has any `plant-*` folder with summaries; `ideal` are `dir`'s own.
pub fn plants_section(dir: &Path, ideal: &[Experiment]) -> Result<Option<String>, TableError> {
    let read_dir = |source| TableError::ReadDir {
        path: dir.to_path_buf(),
        source,
    };
    let mut plant_dirs = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_dir)? {
        let entry = entry.map_err(read_dir)?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(plant) = name.strip_prefix(PLANT_DIR_PREFIX)
            && entry.path().is_dir()
        {
            plant_dirs.push((plant.to_string(), entry.path()));
        }
    }
    plant_dirs.sort();
    let mut columns = vec![("ideal".to_string(), ideal.to_vec())];
    for (plant, path) in plant_dirs {
        let exps = read_experiments(&path)?;
        if !exps.is_empty() {
            columns.push((plant, exps));
        }
    }
    if columns.len() < 2 {
        return Ok(None);
    }
    let mut md = String::from(
        "\n## Plants\n\nThe experiments on each plant (`launch/run.sh --plant NAME`, \
         `launch/plants/NAME.toml`; `ideal` is the URDF itself): success, the smallest ZMP \
         margin to the support's ends and castor normal force, and the estimator's RMS errors \
         against the truth (joint positions, COM, ZMP). Each plant's own table is in its \
         folder (`plant-NAME/README.md`).\n\n",
    );
    md.push_str(&plants_table(&columns));
    Ok(Some(md))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn no_plant_folders_no_section() {
        let dir = std::env::temp_dir().join(format!("aerobot-plants-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("plant-x")).unwrap();
        assert_eq!(plants_section(&dir, &[]).unwrap(), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
