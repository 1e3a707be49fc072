//! Studies in Python: `Study` (a study file, its cases run anywhere) and `SweepFolder` (a
//! results folder held for one sweep), over [`caudal_study::study`]. A local sweep is
//! [`caudal_study::study::sweep_with`]; a distributed one (the Ray executor of
//! `caudal.sweep`) opens the folder here, runs chunks of [`SweepFolder::todo`] with
//! [`Study::run_cases`] on its workers and appends the rows they return, so both write the
//! same `results.csv` and `results.parquet` through the same code.

use crate::stepping::py_err;
use caudal_study::study::{self, Row, SweepOptions};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Mutex;

/// A row as it crosses to Python: (case, parameter values, metrics, wall time s, error).
pub type PyRow = (usize, Vec<f64>, Vec<f64>, f64, Option<String>);

fn to_py(r: Row) -> PyRow {
    (r.case, r.values, r.metrics, r.wall_time_s, r.error)
}

fn from_py(r: PyRow) -> Row {
    Row {
        case: r.0,
        values: r.1,
        metrics: r.2,
        wall_time_s: r.3,
        error: r.4,
    }
}

/// A loaded study file.
#[pyclass(module = "caudal._caudal", frozen)]
pub struct Study {
    study: study::Study,
    path: PathBuf,
}

#[pymethods]
impl Study {
    /// Read and check a study file (TOML).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let s = py.detach(|| study::Study::load(&path)).map_err(py_err)?;
        Ok(Self { study: s, path })
    }

    /// The study file's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Number of cases.
    #[getter]
    fn n_cases(&self) -> usize {
        self.study.n_cases()
    }

    /// Columns of `results.csv`.
    #[getter]
    fn header(&self) -> Vec<String> {
        self.study.header()
    }

    /// Parameter names, in column order.
    #[getter]
    fn parameters(&self) -> Vec<String> {
        self.study.params.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Run the given cases (in parallel on this process's threads, GIL released); one row
    /// per case, in the order given.
    fn run_cases(&self, py: Python<'_>, cases: Vec<usize>) -> PyResult<Vec<PyRow>> {
        let n = self.study.n_cases();
        if let Some(k) = cases.iter().find(|&&k| k >= n) {
            return Err(crate::InputError::new_err(format!(
                "case = {k} is out of range: 0 ≤ case < {n}"
            )));
        }
        let s = &self.study;
        Ok(py.detach(|| cases.par_iter().map(|&k| to_py(s.run(k))).collect()))
    }

    /// A local sweep (`caudal sweep`): every case of shard `(K, N)` on this machine's cores,
    /// into `out` (resumed) if given; returns the rows sorted by case and the notes.
    /// `progress(done, total)` is called (with the GIL) as cases finish.
    #[pyo3(signature = (out=None, shard=(0, 1), fresh=false, progress=None))]
    fn sweep(
        &self,
        py: Python<'_>,
        out: Option<PathBuf>,
        shard: (usize, usize),
        fresh: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<(Vec<PyRow>, Vec<String>)> {
        let opts = SweepOptions {
            shard,
            fresh,
            ..SweepOptions::default()
        };
        let s = &self.study;
        let report = py.detach(|| {
            let tick = |done: usize, total: usize| {
                if let Some(cb) = &progress {
                    Python::attach(|py| {
                        let _ = cb.call1(py, (done, total));
                    });
                }
            };
            study::sweep_with(s, out.as_deref(), &opts, &tick)
        });
        let r = report.map_err(py_err)?;
        Ok((r.rows.into_iter().map(to_py).collect(), r.notes))
    }
}

/// A results folder held for one sweep (locked, claimed, resumed).
#[pyclass(module = "caudal._caudal")]
pub struct SweepFolder {
    folder: Mutex<Option<study::SweepFolder>>,
}

impl SweepFolder {
    fn with<T>(&self, f: impl FnOnce(&mut study::SweepFolder) -> PyResult<T>) -> PyResult<T> {
        let mut g = self
            .folder
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the sweep folder failed in another thread"))?;
        match g.as_mut() {
            Some(folder) => f(folder),
            None => Err(PyRuntimeError::new_err(
                "the sweep folder is already finished",
            )),
        }
    }

    fn take(&self) -> Option<study::SweepFolder> {
        self.folder.lock().ok().and_then(|mut g| g.take())
    }
}

#[pymethods]
impl SweepFolder {
    /// Lock and claim `out` for `study`, reading back the rows already there.
    #[staticmethod]
    #[pyo3(signature = (study, out, fresh=false))]
    fn open(study: &Study, out: PathBuf, fresh: bool) -> PyResult<Self> {
        let f = study::SweepFolder::open(&study.study, &out, fresh).map_err(py_err)?;
        Ok(Self {
            folder: Mutex::new(Some(f)),
        })
    }

    /// The cases of shard `(K, N)` still to run.
    #[pyo3(signature = (study, shard=(0, 1)))]
    fn todo(&self, study: &Study, shard: (usize, usize)) -> PyResult<Vec<usize>> {
        self.with(|f| Ok(f.todo(&study.study, shard)))
    }

    /// How many rows are finished.
    fn done(&self) -> PyResult<usize> {
        self.with(|f| Ok(f.done().len()))
    }

    /// Append finished rows (each flushed at once; a case already there is skipped).
    /// Returns how many were written.
    fn append(&self, rows: Vec<PyRow>) -> PyResult<usize> {
        self.with(|f| {
            let mut n = 0;
            for r in rows {
                n += usize::from(f.append(from_py(r)).map_err(py_err)?);
            }
            Ok(n)
        })
    }

    /// Write `results.parquet`, release the folder and return every row sorted by case
    /// with the notes.
    fn finish(&self, study: &Study) -> PyResult<(Vec<PyRow>, Vec<String>)> {
        let f = self
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("the sweep folder is already finished"))?;
        let r = f.finish(&study.study).map_err(py_err)?;
        Ok((r.rows.into_iter().map(to_py).collect(), r.notes))
    }

    /// Release the folder without writing `results.parquet` (the rows stay in results.csv).
    fn close(&self) {
        drop(self.take());
    }
}
