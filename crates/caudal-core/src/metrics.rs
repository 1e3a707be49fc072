//! Swimming metrics of a [`Trajectory`], by the same estimator as measured swims.
//!
//! [`summarize`] hands the trajectory to `caudal_lab::analysis` as plain series — it is
//! uniformly sampled and has no gaps — with beat cycles tiled at the gait period from `t = 0`
//! (the gait's start): speed per cycle on the head path averaged over one period, the steady
//! window (from the first cycle after which every cycle speed stays within 5 % of the mean of
//! the rest, at least 3 cycles), yaw rate, turning radius (circle fit of the averaged path, or
//! `U/|ω|` per cycle on a short arc; none for straight swimming), fin-tip amplitude (3-harmonic
//! fit per cycle), each with the uncertainty rule of `caudal_lab::analysis` (max of half the
//! spread over the cycles and the Student-t 95 % standard error). Power and thrust are cycle
//! means of the integrator's exact quadratures, under the same steady rule. The method is
//! documented once, in `caudal_lab::analysis`.
//!
//! The named keys of a summary (`speed_m_s`, `cot`, … of `caudal simulate --json` and the
//! results columns of `caudal sweep`) are written once, in [`Summary::entries`]; what a pool
//! measurement of the same run reports is [`Summary::measured`].

use crate::sim::{Trajectory, Q_BAL, Q_MECH};
use caudal_lab::analysis::{
    estimate_log, estimate_swim_with, AnalysisSettings, LogEstimate, LogValues, Metrics,
    SwimEstimate, SwimSeries,
};
pub use caudal_lab::Estimate;

/// Summary of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Mean swimming speed over the window along the heading, m/s: negative when the robot goes
    /// backwards (module docs).
    pub speed: f64,
    /// Mean actuator power (eq. 3.26), W.
    pub mean_power: f64,
    /// Mean electrical power through the servo model, W.
    pub electrical_power: f64,
    /// CoT from actuator power, P/(m g U) (eq. 3.24), dimensionless.
    pub cot: Option<f64>,
    /// CoT from actuator power, P/(m U) (eq. 4.35), J/(m·kg).
    pub cot_specific: Option<f64>,
    /// CoT from electrical power, P/(m g U).
    pub cot_electrical: Option<f64>,
    /// CoT from electrical power, P/(m U), J/(m·kg).
    pub cot_electrical_specific: Option<f64>,
    /// Stride length V/f, m.
    pub stride_length: f64,
    /// Stride length in body lengths per cycle.
    pub stride_length_bl: f64,
    /// Speed in body lengths per second.
    pub speed_bl_s: f64,
    /// Mean yaw rate, rad/s (positive: turning left, counter-clockwise).
    pub yaw_rate: f64,
    /// Turning radius, m (`None` when swimming straight or clamped).
    pub turning_radius: Option<f64>,
    /// Fin-tip lateral amplitude in the head frame (half peak-to-peak), m.
    pub fin_tip_amplitude: f64,
    /// Mean thrust on the rig (clamped mode), N.
    pub thrust: Option<f64>,
    /// Whether the window met the steady rule.
    pub steady: bool,
    /// Periods averaged.
    pub cycles_averaged: usize,
    /// Window start and end, s.
    pub window: (f64, f64),
    /// Robot mass, kg.
    pub mass: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Beat frequency (the gait's), Hz.
    pub frequency: f64,
    /// Each figure with its uncertainty over the cycles of its window.
    pub estimates: SummaryEstimates,
    /// The power balance's miss over the window, relative to the work done there: the change
    /// of kinetic energy (relative to the water) less the work of every load, over the
    /// actuator work plus |that change| (`None` when no work is done). It is zero for exact
    /// integration; above [`ENERGY_RESIDUAL_LIMIT`] the figures may be wrong.
    pub energy_residual: Option<f64>,
}

/// Largest [`Summary::energy_residual`] without a warning: 5 % of the work over the window.
/// The bundled robots sit at 0.5–1.4 % however tight the tolerance (the model's own imbalance,
/// docs/assumptions.md); a badly integrated run misses by far more (the soft fin at
/// rtol = 0.1: 2088, i.e. 208,800 %).
pub const ENERGY_RESIDUAL_LIMIT: f64 = 0.05;

/// The power balance's relative miss over `[t0, t1]` (see [`Summary::energy_residual`]).
pub fn energy_residual(tr: &Trajectory, window: (f64, f64)) -> Option<f64> {
    let n = tr.t.len();
    if n < 2 || tr.kinetic_energy.len() != n || tr.quad.len() != n {
        return None;
    }
    let at = |t: f64| tr.t.partition_point(|&x| x < t - 1e-9).min(n - 1);
    let (k0, k1) = if window.1 > window.0 {
        (at(window.0), at(window.1))
    } else {
        (0, n - 1)
    };
    if k1 <= k0 {
        return None;
    }
    let de = tr.kinetic_energy[k1] - tr.kinetic_energy[k0];
    let work = tr.quad[k1][Q_BAL] - tr.quad[k0][Q_BAL];
    let scale = (tr.quad[k1][Q_MECH] - tr.quad[k0][Q_MECH]).abs() + de.abs();
    (scale > 1e-12).then(|| (de - work).abs() / scale)
}

/// The estimates behind a [`Summary`], with their uncertainties (`caudal_lab::analysis`'s rule).
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryEstimates {
    /// Speed, m/s.
    pub speed: Estimate,
    /// Yaw rate, rad/s.
    pub yaw_rate: Option<Estimate>,
    /// Turning radius, m.
    pub turning_radius: Option<Estimate>,
    /// Fin-tip amplitude, m.
    pub fin_tip_amplitude: Option<Estimate>,
    /// Actuator power, W.
    pub mean_power: Estimate,
    /// Electrical power, W.
    pub electrical_power: Estimate,
    /// Rig thrust, N (clamped mode).
    pub thrust: Option<Estimate>,
}

/// Robot constants the metrics need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricInputs {
    /// Robot mass, kg.
    pub mass: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Whether thrust (clamped mode) is meaningful.
    pub clamped: bool,
}

/// Gait periods a swimming run needs for a summary: one whole cycle (tiled from the start)
/// half a period clear of the run's end (the cycle-averaged path needs half a period on either
/// side). A summary of fewer than 3 steady cycles says `steady = false`.
pub const MIN_PERIODS: f64 = 2.5;

/// Gait periods a clamped (rig) run needs for a summary: two whole cycles of thrust.
pub const MIN_PERIODS_CLAMPED: f64 = 2.0;

/// The periods a run needs for a summary: [`MIN_PERIODS_CLAMPED`] on the rig, else [`MIN_PERIODS`].
pub fn min_periods(clamped: bool) -> f64 {
    if clamped {
        MIN_PERIODS_CLAMPED
    } else {
        MIN_PERIODS
    }
}

/// Compute the summary; `None` when a swimming run holds no beat cycle that lies half a period
/// clear of its start and end (it needs [`MIN_PERIODS`]), or a clamped run fewer than 2 whole
/// cycles. A window that is not steady gives `steady = false`, a warning and no turning radius.
pub fn summarize(tr: &Trajectory, inp: &MetricInputs) -> Option<Summary> {
    if tr.samples_per_cycle == 0 || !(tr.period.is_finite() && tr.period > 0.0) {
        return None;
    }
    let f = 1.0 / tr.period;
    let column = |i: usize| tr.quad.iter().map(|q| q[i]).collect::<Vec<f64>>();
    let log = |i: usize| -> Option<LogEstimate> {
        estimate_log(&tr.t, LogValues::RunningIntegral(&column(i)), f).ok()
    };
    let mech = log(0)?;
    let elec = log(1)?;
    let thrust = if inp.clamped { Some(log(2)?) } else { None };
    let series = SwimSeries {
        t: &tr.t,
        x: &tr.x,
        y: &tr.y,
        heading: &tr.yaw,
        tip_lateral: Some(&tr.tip_lateral),
    };
    let swim = match estimate_swim_with(&series, f, Some(inp.body_length), 1) {
        Ok(s) => s,
        // On the rig the head does not move: a short run still has its thrust.
        Err(_) if inp.clamped => SwimEstimate {
            speed_m_s: Estimate {
                value: 0.0,
                uncertainty: 0.0,
                samples: 0,
            },
            yaw_rate_rad_s: None,
            turning_radius_m: None,
            fin_tip_amplitude_m: None,
            steady: false,
            window_s: (0.0, 0.0),
            cycles: 0,
            periods_s: Vec::new(),
            notes: Vec::new(),
        },
        Err(_) => return None,
    };
    let speed = swim.speed_m_s.value;
    let yaw_rate = swim.yaw_rate_rad_s.map_or(0.0, |e| e.value);
    // A radius from a window that is not steady (a short run, a transient) is no radius.
    let turning_radius = swim
        .turning_radius_m
        .filter(|_| !inp.clamped && swim.steady);
    // The window: the swim's, or the rig thrust's when clamped.
    let (steady, cycles_averaged, window) = match &thrust {
        Some(t) => (t.steady, t.cycles, t.window_s),
        None => (swim.steady, swim.cycles, swim.window_s),
    };
    // CoT only for a forward (positive) speed: a robot carried backwards has no cost of transport.
    let moving = !inp.clamped && speed > 0.0;
    let cot_of = |p: f64, g: f64| moving.then(|| p / (inp.mass * g * speed));
    let (p_mech, p_elec) = (mech.value.value, elec.value.value);
    Some(Summary {
        speed,
        mean_power: p_mech,
        electrical_power: p_elec,
        cot: cot_of(p_mech, inp.gravity),  // eq. (3.24)
        cot_specific: cot_of(p_mech, 1.0), // eq. (4.35)
        cot_electrical: cot_of(p_elec, inp.gravity),
        cot_electrical_specific: cot_of(p_elec, 1.0),
        stride_length: speed / f,
        stride_length_bl: speed / f / inp.body_length,
        speed_bl_s: speed / inp.body_length,
        yaw_rate,
        turning_radius: turning_radius.map(|e| e.value),
        fin_tip_amplitude: swim.fin_tip_amplitude_m.map_or(f64::NAN, |e| e.value),
        thrust: thrust.as_ref().map(|t| t.value.value),
        steady,
        cycles_averaged,
        window,
        mass: inp.mass,
        body_length: inp.body_length,
        gravity: inp.gravity,
        frequency: f,
        energy_residual: energy_residual(tr, window),
        estimates: SummaryEstimates {
            speed: swim.speed_m_s,
            yaw_rate: swim.yaw_rate_rad_s,
            turning_radius,
            fin_tip_amplitude: swim.fin_tip_amplitude_m,
            mean_power: mech.value,
            electrical_power: elec.value,
            thrust: thrust.map(|t| t.value),
        },
    })
}

/// A summary figure under its key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MetricValue {
    /// A number (`NaN` where the run cannot give it).
    Number(f64),
    /// A number the run does not define (JSON `null`).
    Missing,
    /// Yes or no.
    Flag(bool),
    /// A count.
    Count(usize),
}

impl MetricValue {
    /// As a number: `NaN` when missing, 1 or 0 for a flag.
    pub fn as_f64(self) -> f64 {
        match self {
            MetricValue::Number(x) => x,
            MetricValue::Missing => f64::NAN,
            MetricValue::Flag(b) => f64::from(u8::from(b)),
            MetricValue::Count(n) => n as f64,
        }
    }
}

impl From<Option<f64>> for MetricValue {
    fn from(x: Option<f64>) -> Self {
        x.map_or(MetricValue::Missing, MetricValue::Number)
    }
}

/// Keys of [`Summary::entries`], named by quantity and unit. The first [`COLUMN_KEYS`]`.len()`
/// are the results columns of a study, in order; the window follows.
pub const SUMMARY_KEYS: [&str; 22] = [
    "speed_m_s",
    "speed_bl_s",
    "mean_power_w",
    "electrical_power_w",
    "cot",
    "cot_j_per_m_kg",
    "cot_electrical",
    "cot_electrical_j_per_m_kg",
    "stride_length_m",
    "stride_length_bl",
    "yaw_rate_deg_s",
    "turning_radius_m",
    "turning_radius_bl",
    "fin_tip_amplitude_m",
    "thrust_n",
    "steady",
    "cycles_averaged",
    "mass_kg",
    "body_length_m",
    "energy_residual",
    "window_start_s",
    "window_end_s",
];

/// The metric columns of a study's results file, in order (the first keys of
/// [`SUMMARY_KEYS`]).
pub const COLUMN_KEYS: [&str; 20] = {
    let mut k = [""; 20];
    let mut i = 0;
    while i < 20 {
        k[i] = SUMMARY_KEYS[i];
        i += 1;
    }
    k
};

impl Summary {
    /// The summary under its named keys ([`SUMMARY_KEYS`], in that order): `mean_power_w` is the
    /// actuator power of eq. (3.26) and `cot`, `cot_j_per_m_kg` its CoT forms; the electrical
    /// ones carry `electrical` in their key; angles in degrees.
    pub fn entries(&self) -> [(&'static str, MetricValue); 22] {
        use MetricValue::{Count, Flag, Number};
        let values = [
            Number(self.speed),
            Number(self.speed_bl_s),
            Number(self.mean_power),
            Number(self.electrical_power),
            self.cot.into(),
            self.cot_specific.into(),
            self.cot_electrical.into(),
            self.cot_electrical_specific.into(),
            self.forward().then_some(self.stride_length).into(),
            self.forward().then_some(self.stride_length_bl).into(),
            Number(self.yaw_rate.to_degrees()),
            self.turning_radius.into(),
            self.turning_radius.map(|r| r / self.body_length).into(),
            Number(self.fin_tip_amplitude),
            self.thrust.into(),
            Flag(self.steady),
            Count(self.cycles_averaged),
            Number(self.mass),
            Number(self.body_length),
            self.energy_residual.into(),
            Number(self.window.0),
            Number(self.window.1),
        ];
        let mut out = [("", MetricValue::Missing); 22];
        for (o, (k, v)) in out.iter_mut().zip(SUMMARY_KEYS.iter().zip(values)) {
            *o = (k, v);
        }
        out
    }

    /// Whether the robot moves forward (a positive `speed`): only then do CoT and stride mean
    /// anything.
    pub fn forward(&self) -> bool {
        self.speed > 0.0
    }

    /// What may make a figure of this summary misleading, in words (empty: nothing known).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(r) = self.energy_residual.filter(|&r| r > ENERGY_RESIDUAL_LIMIT) {
            w.push(format!(
                "energy_residual = {r:.3}: the power balance over the window misses by more than {:.0} % of the work done, so the integration is not accurate enough for these figures (lower rtol)",
                100.0 * ENERGY_RESIDUAL_LIMIT
            ));
        }
        if !self.steady {
            w.push(format!(
                "steady = false: the figures average {} beat cycle(s) from {:.3} s to {:.3} s in which the {} is not yet steady (3 steady cycles are needed; run longer){}",
                self.cycles_averaged,
                self.window.0,
                self.window.1,
                if self.thrust.is_some() { "thrust" } else { "speed or yaw rate" },
                if self.thrust.is_none() { "; turning_radius is null" } else { "" }
            ));
        }
        if self.thrust.is_none() && !self.forward() {
            w.push(format!(
                "speed_m_s = {:.4} m/s is not positive (the robot goes backwards or stands): cot and stride are null",
                self.speed
            ));
        }
        w
    }

    /// The figures a pool measurement of this run reports, keyed as a measured run
    /// (`caudal_lab::analysis::Metrics`): the power and CoT are the electrical ones (what a
    /// power log measures), the swimming figures are absent on the rig, thrust only on it.
    pub fn measured(&self) -> Metrics {
        let e = &self.estimates;
        let swimming = self.thrust.is_none();
        let mut m = Metrics {
            frequency_hz: Some(Estimate {
                value: self.frequency,
                uncertainty: 0.0,
                samples: self.cycles_averaged,
            }),
            speed_m_s: swimming.then_some(e.speed),
            yaw_rate_deg_s: e.yaw_rate.filter(|_| swimming).map(|w| Estimate {
                value: w.value.to_degrees(),
                uncertainty: w.uncertainty.to_degrees(),
                samples: w.samples,
            }),
            turning_radius_m: e.turning_radius.filter(|_| swimming),
            fin_tip_amplitude_m: e.fin_tip_amplitude,
            thrust_n: e.thrust,
            mean_power_w: Some(e.electrical_power),
            steady_from_s: self.steady.then_some(self.window.0),
            steady_to_s: self.steady.then_some(self.window.1),
            cycles: self.cycles_averaged,
            ..Metrics::default()
        };
        m.derive(&AnalysisSettings {
            mass_kg: Some(self.mass),
            body_length_m: Some(self.body_length),
            gravity_m_s2: self.gravity,
            ..AnalysisSettings::default()
        });
        m
    }
}
