//! `Hematocrit`: the hematocrit behind an advancing interface and the
//! effective viscosity and advancing velocity that follow from it (docs/method.md §10,
//! seed §3.3.3, Fig. 3.8), published as the series `interface.csv`.
//!
//! The interface is the window's right end (with `window: FollowInterface`
//! it is the meniscus, within 2h). For each sample width w (default 4, 6
//! and 8 µm), the hematocrit φ_w is the area of the cell polygons clipped
//! to the strip [x_i − w, x_i] (exact: [`area_in_strip`]) over the strip's
//! area w·H. From it:
//!
//! - ν_eff/ν = 1/(1 − φ/φm)² (Quemada's form, [3.3.1]);
//! - the advancing velocity u = K/√t with K = a·√(1/ν_eff) ([3.3.2]), and
//!   K/K₀ = √(ν/ν_eff) = 1 − φ/φm, the slow-down against a cell-free fluid.
//!
//! φm (`max_hematocrit`) is not stated by the seed; Quemada's φm spans
//! ≈ 0.5–1.1 with the shear rate (docs/references.md §7). The default
//! 0.6 is the low-shear end (intrinsic viscosity k₀ = 2/φm ≈ 3.3): a slug
//! behind the interface moves nearly as a plug. The seed calls `a` "a
//! constant"; the default is Washburn's for a slit of the channel's height H
//! filled by surface tension σ at contact angle θc: x² = σ H cos θc t/(3µ),
//! so u = √(σ H cos θc / (12 ρ)) · √(1/ν) / √t, i.e. a = √(σ H cos θc / (12ρ)),
//! with σ = 0.05 N/m (plasma) and θc = 0 (`surface_tension`,
//! `contact_angle`). Neither changes φ_w; φm sets ν_eff and K/K₀; a only
//! scales u.
//!
//! Columns per width, e.g. for 4 µm: `phi_4um, nu_ratio_4um, k_ratio_4um,
//! u_4um` (u \[m/s\] is left NaN at t = 0), after `x_interface` \[m\].
//!
//! Reads: Membrane positions, the domain, the clock, Params. Writes: the
//! `interface` series.

use crate::prelude::*;

/// The hematocrit in strips behind the interface, ν_eff and the advancing velocity.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Hematocrit {
    /// Sample widths w behind the interface \[m\].
    pub widths: Vec<f64>,
    /// φm, the maximum hematocrit of ν_eff = ν/(1 − φ/φm)².
    pub max_hematocrit: f64,
    /// σ [N/m] of Washburn's coefficient a.
    pub surface_tension: f64,
    /// θc \[rad\] of Washburn's coefficient a.
    pub contact_angle: f64,
}

impl Default for Hematocrit {
    fn default() -> Self {
        Hematocrit {
            widths: vec![4e-6, 6e-6, 8e-6],
            max_hematocrit: 0.6,
            surface_tension: 0.05,
            contact_angle: 0.0,
        }
    }
}

/// φ of the strip [x1 − w, x1] × [0, H] from the cell polygons `cells`.
pub fn strip_hematocrit<'a>(
    cells: impl Iterator<Item = &'a [DVec2]>,
    x1: f64,
    w: f64,
    height: f64,
) -> f64 {
    cells.map(|p| area_in_strip(p, x1 - w, x1)).sum::<f64>() / (w * height)
}

impl Hematocrit {
    fn publish(&self, world: &mut World, res: &mut Resources, t: f64) {
        let d = &res.domain;
        let x1 = d.origin.x + d.size.x;
        // in cell-id order, so the sums do not depend on storage order
        let cells = cells_mut(world);
        let nu = res.params.viscosity / res.params.density.max(f64::MIN_POSITIVE);
        let a = (self.surface_tension * d.size.y * self.contact_angle.cos()
            / (12.0 * res.params.density.max(f64::MIN_POSITIVE)))
        .sqrt();
        let mut values = vec![x1];
        for &w in &self.widths {
            let phi = strip_hematocrit(
                cells.iter().map(|(_, m)| m.positions.as_slice()),
                x1,
                w,
                d.size.y,
            );
            let k_ratio = 1.0 - phi / self.max_hematocrit;
            let nu_eff = nu / (k_ratio * k_ratio);
            let u = if t > 0.0 {
                a * (1.0 / nu_eff).sqrt() / t.sqrt()
            } else {
                f64::NAN
            };
            values.extend([phi, 1.0 / (k_ratio * k_ratio), k_ratio, u]);
        }
        res.series.insert(
            "interface".into(),
            Series {
                columns: self.columns(),
                values,
            },
        );
    }

    fn columns(&self) -> Vec<String> {
        let mut c = vec!["x_interface".to_string()];
        for w in &self.widths {
            let w = format!("{}um", (w * 1e6 * 1e3).round() / 1e3);
            for q in ["phi", "nu_ratio", "k_ratio", "u"] {
                c.push(format!("{q}_{w}"));
            }
        }
        c
    }
}

impl System for Hematocrit {
    fn name(&self) -> &'static str {
        "Hematocrit"
    }

    fn setup(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        let bad = |m: String| {
            Err(SimError::Setup {
                system: "Hematocrit".into(),
                message: m,
            })
        };
        if res.domain.periodic[1] {
            return bad("needs walls in y (the strip's height is the channel's)".into());
        }
        if self.widths.is_empty()
            || self
                .widths
                .iter()
                .any(|w| !(*w > 0.0 && *w <= res.domain.size.x))
        {
            return bad(format!("needs widths in (0, L]; got {:?} m", self.widths));
        }
        if !(self.max_hematocrit > 0.0 && self.max_hematocrit <= 1.0) {
            return bad(format!(
                "needs max_hematocrit in (0, 1], got {}",
                self.max_hematocrit
            ));
        }
        if res.params.density <= 0.0 {
            return bad("needs a fluid density (the NavierStokes model)".into());
        }
        self.publish(world, res, res.clock.time);
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let t = (ctx.res.clock.step + 1) as f64 * ctx.res.clock.dt;
        self.publish(ctx.world, ctx.res, t);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::DIAGNOSTICS
    }
}

impl Configurable for Hematocrit {
    const DOC: &'static str = "hematocrit in strips behind the interface (the window's right end), nu_eff/nu = 1/(1 - phi/phi_m)^2 and the advancing velocity K/sqrt(t): the series interface.csv";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "widths",
            dim: Dim::Length,
            doc: "sample widths w behind the interface (default 4, 6, 8 um)",
        },
        ParamDoc {
            name: "max_hematocrit",
            dim: Dim::None,
            doc: "phi_m of nu_eff = nu/(1 - phi/phi_m)^2 (default 0.6, Quemada's low-shear end)",
        },
        ParamDoc {
            name: "surface_tension",
            dim: Dim::None,
            doc: "sigma [N/m] of Washburn's a = sqrt(sigma H cos(theta_c)/(12 rho)) (default 0.05)",
        },
        ParamDoc {
            name: "contact_angle",
            dim: Dim::None,
            doc: "theta_c [rad] of Washburn's a (default 0)",
        },
    ];
}
