//! `SteadyState`: stops the run once every cell's inclination angle and
//! tank-treading velocity have settled, instead of at a guessed time.
//!
//! The step is cut into windows of `window` simulated seconds (default one
//! strain unit 1/γ̇). At the end of each window the system takes the means of
//! each cell's inclination ψ (principal axis of the second area moment) and
//! tank-treading velocity v_tt over it; the run is steady when, over the last
//! `windows` windows, the means of ψ span at most `angle_tolerance` and those
//! of v_tt at most `velocity_tolerance` times their mean magnitude, for every
//! cell. It then asks the run to stop after this step (`Resources::stop`),
//! records the last window's means as counters `SteadyState.cell<k>.angle`
//! and `.tt_velocity` (v_tt scaled by γ̇R0/2 when a shear rate is defined),
//! and the time it became steady as `SteadyState.time`. Window means are
//! also recorded as they come, so summary.json shows how close a run is.
//!
//! Reads: Membrane positions and velocities, the clock, Params.shear_rate.
//! Writes: Resources::stop, counters.

use crate::prelude::*;

/// Stops the run when the cells' inclination and tank-treading velocity are steady.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SteadyState {
    /// Window length \[s\]; 0 means one strain unit, 1/γ̇.
    pub window: f64,
    /// How many consecutive window means must agree.
    pub windows: usize,
    /// Largest spread of the window means of ψ \[rad\].
    pub angle_tolerance: f64,
    /// Largest spread of the window means of v_tt, relative to their mean magnitude.
    pub velocity_tolerance: f64,
    /// Do not stop before this time \[s\] (the start-up transient).
    pub min_time: f64,
    #[serde(skip)]
    length: f64,
    /// Per cell: the sums of ψ and v_tt over the current window.
    #[serde(skip)]
    sums: Vec<[f64; 2]>,
    #[serde(skip)]
    samples: u64,
    /// Per finished window, per cell: (mean ψ, mean v_tt).
    #[serde(skip)]
    means: Vec<Vec<[f64; 2]>>,
}

impl Default for SteadyState {
    fn default() -> Self {
        SteadyState {
            window: 0.0,
            windows: 3,
            angle_tolerance: 0.25_f64.to_radians(),
            velocity_tolerance: 0.01,
            min_time: 0.0,
            length: 0.0,
            sums: Vec::new(),
            samples: 0,
            means: Vec::new(),
        }
    }
}

impl SteadyState {
    /// Whether the last `windows` window means agree within the tolerances.
    fn settled(&self) -> bool {
        let k = self.windows;
        if self.means.len() < k || self.means.last().is_none_or(|m| m.is_empty()) {
            return false;
        }
        let recent = &self.means[self.means.len() - k..];
        if recent.iter().any(|m| m.len() != recent[0].len()) {
            return false;
        }
        (0..recent[0].len()).all(|cell| {
            let spread = |q: usize| {
                let v = recent.iter().map(|m| m[cell][q]);
                let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                });
                (hi - lo, 0.5 * (hi.abs() + lo.abs()))
            };
            let (da, _) = spread(0);
            let (dv, mv) = spread(1);
            da <= self.angle_tolerance && dv <= self.velocity_tolerance * mv
        })
    }
}

impl System for SteadyState {
    fn name(&self) -> &'static str {
        "SteadyState"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        let fail = |message: String| SimError::Setup {
            system: "SteadyState".into(),
            message,
        };
        self.length = if self.window > 0.0 {
            self.window
        } else {
            match res.params.shear_rate {
                Some(g) if g != 0.0 => 1.0 / g.abs(),
                _ => {
                    return Err(fail(
                        "needs a window (there is no shear rate to take one strain unit from)"
                            .into(),
                    ));
                }
            }
        };
        if self.windows < 2 || !(self.angle_tolerance > 0.0) || !(self.velocity_tolerance > 0.0) {
            return Err(fail(format!(
                "needs windows >= 2 and positive tolerances (windows {}, angle_tolerance {}, velocity_tolerance {})",
                self.windows, self.angle_tolerance, self.velocity_tolerance
            )));
        }
        if self.length < res.clock.dt {
            return Err(fail(format!(
                "the window ({:e} s) is shorter than a step ({:e} s)",
                self.length, res.clock.dt
            )));
        }
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let shear = ctx.res.params.shear_rate;
        let mut n = 0;
        let cells = cells_mut(ctx.world);
        if cells.len() != self.sums.len() {
            // first step, or a cell left the window: this window starts
            // afresh, and windows of other cell counts are not compared
            self.sums = vec![[0.0; 2]; cells.len()];
            self.samples = 0;
        }
        for ((_, m), sum) in cells.iter().zip(&mut self.sums) {
            let d = CellDiagnostics::of(m, shear);
            sum[0] += d.angle;
            sum[1] += d.tt_velocity;
            n += m.len();
        }
        self.samples += 1;
        // the step that ends at t closes window w when t crosses (w + 1)·length
        let clock = &ctx.res.clock;
        let t = (clock.step + 1) as f64 * clock.dt;
        let window_end = (self.means.len() + 1) as f64 * self.length;
        if t + 0.5 * clock.dt >= window_end {
            let s = self.samples as f64;
            let means: Vec<[f64; 2]> = self.sums.iter().map(|x| [x[0] / s, x[1] / s]).collect();
            for (c, m) in means.iter().enumerate() {
                ctx.res
                    .counters
                    .record(&format!("SteadyState.cell{c}.angle"), m[0]);
                ctx.res
                    .counters
                    .record(&format!("SteadyState.cell{c}.tt_velocity"), m[1]);
            }
            self.means.push(means);
            self.sums.iter_mut().for_each(|x| *x = [0.0; 2]);
            self.samples = 0;
            if t >= self.min_time && self.settled() && ctx.res.stop.is_none() {
                ctx.res.counters.record("SteadyState.time", t);
                ctx.res.stop = Some(format!(
                    "steady: the last {} window means of every cell's inclination and tank-treading velocity agree (t = {t:e} s)",
                    self.windows
                ));
            }
        }
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::MEMBRANE_VELOCITIES
    }

    fn writes(&self) -> Access {
        Access::DIAGNOSTICS
    }

    fn save_state(&self) -> State {
        let mut s = State::new();
        s.put("sums", self.sums.iter().flatten().copied().collect());
        s.put("samples", vec![self.samples as f64]);
        s.put("cells", vec![self.sums.len() as f64]);
        s.put(
            "means",
            self.means.iter().flatten().flatten().copied().collect(),
        );
        s
    }

    fn load_state(&mut self, s: &State) -> Result<(), String> {
        let cells = s.get_len("cells", Some(1))?[0] as usize;
        let sums = s.get_len("sums", Some(2 * cells))?;
        self.sums = sums.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        self.samples = s.get_len("samples", Some(1))?[0] as u64;
        let means = s.get("means")?;
        let per_window = (2 * cells).max(1);
        if means.len() % per_window != 0 {
            return Err("window means do not match the cell count".into());
        }
        self.means = means
            .chunks_exact(per_window)
            .map(|w| w.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
            .collect();
        Ok(())
    }
}

impl Configurable for SteadyState {
    const DOC: &'static str = "stops the run once every cell's inclination and tank-treading velocity are steady (window means agree)";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "window",
            dim: Dim::Time,
            doc: "window length (default 0: one strain unit 1/shear rate)",
        },
        ParamDoc {
            name: "windows",
            dim: Dim::None,
            doc: "consecutive window means that must agree (default 3)",
        },
        ParamDoc {
            name: "angle_tolerance",
            dim: Dim::None,
            doc: "largest spread of the inclination means, radians (default 0.25 degrees)",
        },
        ParamDoc {
            name: "velocity_tolerance",
            dim: Dim::None,
            doc: "largest spread of the tank-treading velocity means, relative (default 0.01)",
        },
        ParamDoc {
            name: "min_time",
            dim: Dim::Time,
            doc: "do not stop before this time (default 0)",
        },
    ];
}
