//! What a report shows: its rows, piston counts and cells, and where each
//! cell's run lives. A study's report shows the cells its latest command
//! named ([`Scope::Requested`], what `host compare` writes) or every cell it
//! holds, those a narrower rerun set aside too ([`Scope::Everything`], what
//! `host report STUDY` writes); a report of run folders shows the folders
//! given ([`super::run_folders`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::compare::study::{Cell, PluginRecord, Study, Variant};

/// Which of a study's cells a report shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// The cells the study's latest `host compare` named.
    Requested,
    /// Every cell of the study, those set aside by a narrower rerun too.
    Everything,
}

/// Where a report's cells come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    Study(Scope),
    /// `host report RUN...`: the run folders as given.
    RunFolders(Vec<PathBuf>),
}

/// A row of the report's tables.
pub struct ViewRow<'a> {
    pub variant: Variant,
    /// `None` for a row only set-aside cells have, whose objective the
    /// latest command dropped (its record went with it).
    pub plugin: Option<&'a PluginRecord>,
    /// Every cell of the row is one the latest command did not name.
    pub set_aside: bool,
}

/// A cell of the report and its run folder.
pub struct ViewCell<'a> {
    pub cell: &'a Cell,
    pub run_dir: PathBuf,
    pub set_aside: bool,
}

pub struct View<'a> {
    pub study: &'a Study,
    pub source: Source,
    pub rows: Vec<ViewRow<'a>>,
    pub n_pistons: Vec<u32>,
    pub cells: Vec<ViewCell<'a>>,
    /// Cells of the study this report leaves out (set aside, in a
    /// [`Scope::Requested`] report).
    pub hidden: usize,
}

impl<'a> View<'a> {
    /// The cells of the study in `dir` that `scope` shows, each in its
    /// folder under `dir`.
    pub fn of_study(study: &'a Study, dir: &Path, scope: Scope) -> View<'a> {
        let mut rows = grid_rows(study);
        let mut n_pistons = study.grid.n_pistons.clone();
        let mut cells: Vec<ViewCell<'a>> = study
            .cells
            .iter()
            .map(|cell| ViewCell {
                cell,
                run_dir: dir.join(cell.rel_dir()),
                set_aside: false,
            })
            .collect();
        let mut hidden = 0;
        match scope {
            Scope::Requested => hidden = study.set_aside.len(),
            Scope::Everything => {
                for cell in &study.set_aside {
                    let variant = cell.variant();
                    if !rows.iter().any(|r| r.variant == variant) {
                        rows.push(ViewRow {
                            plugin: study
                                .grid
                                .objectives
                                .iter()
                                .find(|p| p.key == cell.objective),
                            variant,
                            set_aside: true,
                        });
                    }
                    if !n_pistons.contains(&cell.n_pistons) {
                        n_pistons.push(cell.n_pistons);
                    }
                    cells.push(ViewCell {
                        cell,
                        run_dir: dir.join(cell.rel_dir()),
                        set_aside: true,
                    });
                }
            }
        }
        View {
            study,
            source: Source::Study(scope),
            rows,
            n_pistons,
            cells,
            hidden,
        }
    }

    /// A report of run folders: `study` is made from them
    /// ([`super::run_folders::study_of_runs`]), `run_dirs` maps its cell ids
    /// to the folders.
    pub fn of_runs(
        study: &'a Study,
        run_dirs: &HashMap<String, PathBuf>,
        given: Vec<PathBuf>,
    ) -> View<'a> {
        let rows = grid_rows(study);
        let cells = study
            .cells
            .iter()
            .filter_map(|cell| {
                Some(ViewCell {
                    cell,
                    run_dir: run_dirs.get(&cell.id)?.clone(),
                    set_aside: false,
                })
            })
            .collect();
        View {
            study,
            source: Source::RunFolders(given),
            rows,
            n_pistons: study.grid.n_pistons.clone(),
            cells,
            hidden: 0,
        }
    }

    /// Cells of the view that a narrower rerun set aside.
    pub fn set_aside_count(&self) -> usize {
        self.cells.iter().filter(|c| c.set_aside).count()
    }
}

/// The rows of the study's grid, in its order.
fn grid_rows(study: &Study) -> Vec<ViewRow<'_>> {
    study
        .grid
        .variants()
        .into_iter()
        .map(|(variant, plugin)| ViewRow {
            variant,
            plugin: Some(plugin),
            set_aside: false,
        })
        .collect()
}
