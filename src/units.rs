//! Units of a scenario file and their conversion to SI, done once at load.
//!
//! The engine computes in SI. A scenario may declare the units its numbers are
//! written in, either as the `Seed` preset (the dissertation's µm, ms, cm/s,
//! 1/s, g/cm³, g/(cm·s), N) or unit by unit. Every dimensional field of the
//! schema has a [`Dim`]; [`Units::si`] multiplies by the declared unit's factor.

use serde::{Deserialize, Serialize};

/// The physical dimension of a scenario value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Dim {
    /// A pure number (ratios, counts, angles in radians).
    None,
    Length,
    Time,
    Velocity,
    /// Shear rate, 1/time.
    Rate,
    Density,
    /// Dynamic viscosity; also a free-draining drag (force per length per velocity).
    Viscosity,
    Force,
    /// Force per unit length (a membrane node force in 2D), force/length.
    ForcePerLength,
    /// 1/length (a decay rate in space).
    InverseLength,
}

impl Dim {
    /// The SI unit, for printing.
    pub fn si_unit(self) -> &'static str {
        match self {
            Dim::None => "1",
            Dim::Length => "m",
            Dim::Time => "s",
            Dim::Velocity => "m/s",
            Dim::Rate => "1/s",
            Dim::Density => "kg/m^3",
            Dim::Viscosity => "Pa*s",
            Dim::Force => "N",
            Dim::ForcePerLength => "N/m",
            Dim::InverseLength => "1/m",
        }
    }
}

/// A starting set of units; fields of [`UnitsSpec`] override it unit by unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum UnitPreset {
    /// m, s, m/s, 1/s, kg/m³, Pa·s, N.
    #[default]
    SI,
    /// The dissertation's: µm, ms, cm/s, 1/s, g/cm³, g/(cm·s), N.
    Seed,
}

/// `units: (base: Seed, velocity: "um/ms")` in a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnitsSpec {
    pub base: UnitPreset,
    pub length: Option<String>,
    pub time: Option<String>,
    pub velocity: Option<String>,
    pub rate: Option<String>,
    pub density: Option<String>,
    pub viscosity: Option<String>,
    pub force: Option<String>,
}

const LENGTH: &[(&str, f64)] = &[
    ("m", 1.0),
    ("cm", 1e-2),
    ("mm", 1e-3),
    ("um", 1e-6),
    ("µm", 1e-6),
    ("nm", 1e-9),
];
const TIME: &[(&str, f64)] = &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6)];
const VELOCITY: &[(&str, f64)] = &[
    ("m/s", 1.0),
    ("cm/s", 1e-2),
    ("mm/s", 1e-3),
    ("um/s", 1e-6),
    ("µm/s", 1e-6),
    ("um/ms", 1e-3),
    ("µm/ms", 1e-3),
];
const RATE: &[(&str, f64)] = &[("1/s", 1.0), ("1/ms", 1e3)];
const DENSITY: &[(&str, f64)] = &[
    ("kg/m^3", 1.0),
    ("kg/m3", 1.0),
    ("g/cm^3", 1e3),
    ("g/cm3", 1e3),
];
const VISCOSITY: &[(&str, f64)] = &[
    ("Pa*s", 1.0),
    ("Pa s", 1.0),
    ("mPa*s", 1e-3),
    ("g/(cm*s)", 0.1),
    ("g/(cm s)", 0.1),
    ("P", 0.1),
    ("cP", 1e-3),
];
const FORCE: &[(&str, f64)] = &[
    ("N", 1.0),
    ("mN", 1e-3),
    ("uN", 1e-6),
    ("µN", 1e-6),
    ("nN", 1e-9),
    ("pN", 1e-12),
    ("dyn", 1e-5),
];

/// The names of a scenario's units, for printing values in them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitNames {
    pub length: String,
    pub time: String,
    pub velocity: String,
    pub rate: String,
    pub density: String,
    pub viscosity: String,
    pub force: String,
}

impl UnitNames {
    /// The units `spec` declares, the preset's where it declares none
    /// (velocity and rate follow a declared length and time, as in
    /// [`Units::resolve`]). The spec is assumed resolved already.
    pub fn of(spec: &UnitsSpec) -> UnitNames {
        let (length, time, velocity, rate, density, viscosity) = match spec.base {
            UnitPreset::SI => ("m", "s", "m/s", "1/s", "kg/m^3", "Pa*s"),
            UnitPreset::Seed => ("µm", "ms", "cm/s", "1/s", "g/cm^3", "g/(cm s)"),
        };
        let pick = |given: &Option<String>, default: &str| {
            given.as_deref().map_or(default.to_string(), |g| {
                g.trim().replace("um", "µm").replace("us", "µs")
            })
        };
        let (l, t) = (pick(&spec.length, length), pick(&spec.time, time));
        let velocity_default = if spec.length.is_some() || spec.time.is_some() {
            format!("{l}/{t}")
        } else {
            velocity.to_string()
        };
        let rate_default = if spec.time.is_some() {
            format!("1/{t}")
        } else {
            rate.to_string()
        };
        UnitNames {
            velocity: pick(&spec.velocity, &velocity_default),
            rate: pick(&spec.rate, &rate_default),
            density: pick(&spec.density, density),
            viscosity: pick(&spec.viscosity, viscosity),
            force: pick(&spec.force, "N"),
            length: l,
            time: t,
        }
    }

    /// The name of the unit of `dim` (empty for a pure number).
    pub fn of_dim(&self, dim: Dim) -> String {
        match dim {
            Dim::None => String::new(),
            Dim::Length => self.length.clone(),
            Dim::Time => self.time.clone(),
            Dim::Velocity => self.velocity.clone(),
            Dim::Rate => self.rate.clone(),
            Dim::Density => self.density.clone(),
            Dim::Viscosity => self.viscosity.clone(),
            Dim::Force => self.force.clone(),
            Dim::ForcePerLength => format!("{}/{}", self.force, self.length),
            Dim::InverseLength => format!("1/{}", self.length),
        }
    }
}

/// `x` to `digits` significant figures, without float noise or trailing
/// zeros: `7.999999999999999e-5` → `8e-5`, `0.0072699999999999996` →
/// `0.00727`, `275` → `275`, `1.2e-3` → `0.0012`. Plain notation from 1e-3
/// to 1e6, scientific outside.
pub fn round_sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = digits.max(1);
    // round through scientific notation, then let Rust print the shortest form
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    let a = rounded.abs();
    if (1e-3..1e6).contains(&a) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// Resolved conversion factors, file unit → SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    pub length: f64,
    pub time: f64,
    pub velocity: f64,
    pub rate: f64,
    pub density: f64,
    pub viscosity: f64,
    pub force: f64,
}

impl Units {
    pub const SI: Units = Units {
        length: 1.0,
        time: 1.0,
        velocity: 1.0,
        rate: 1.0,
        density: 1.0,
        viscosity: 1.0,
        force: 1.0,
    };

    /// Resolves a spec. The error names the field (`length`, …) and what was expected.
    pub fn resolve(spec: &UnitsSpec) -> Result<Units, (&'static str, String)> {
        let base = match spec.base {
            UnitPreset::SI => Units::SI,
            UnitPreset::Seed => Units {
                length: 1e-6,
                time: 1e-3,
                velocity: 1e-2,
                rate: 1.0,
                density: 1e3,
                viscosity: 0.1,
                force: 1.0,
            },
        };
        fn pick(
            field: &'static str,
            given: &Option<String>,
            table: &[(&str, f64)],
            default: f64,
        ) -> Result<f64, (&'static str, String)> {
            match given {
                None => Ok(default),
                Some(u) => table
                    .iter()
                    .find(|(name, _)| *name == u.trim())
                    .map(|(_, f)| *f)
                    .ok_or_else(|| {
                        let names: Vec<String> =
                            table.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                        (
                            field,
                            format!(
                                "unknown {field} unit \"{u}\", expected one of {}",
                                names.join(", ")
                            ),
                        )
                    }),
            }
        }
        let length = pick("length", &spec.length, LENGTH, base.length)?;
        let time = pick("time", &spec.time, TIME, base.time)?;
        // Unless given, velocity and rate follow the chosen length and time.
        let velocity_default = if spec.length.is_some() || spec.time.is_some() {
            length / time
        } else {
            base.velocity
        };
        let rate_default = if spec.time.is_some() {
            1.0 / time
        } else {
            base.rate
        };
        Ok(Units {
            length,
            time,
            velocity: pick("velocity", &spec.velocity, VELOCITY, velocity_default)?,
            rate: pick("rate", &spec.rate, RATE, rate_default)?,
            density: pick("density", &spec.density, DENSITY, base.density)?,
            viscosity: pick("viscosity", &spec.viscosity, VISCOSITY, base.viscosity)?,
            force: pick("force", &spec.force, FORCE, base.force)?,
        })
    }

    /// The factor that turns a file value of dimension `dim` into SI.
    pub fn factor(&self, dim: Dim) -> f64 {
        match dim {
            Dim::None => 1.0,
            Dim::Length => self.length,
            Dim::Time => self.time,
            Dim::Velocity => self.velocity,
            Dim::Rate => self.rate,
            Dim::Density => self.density,
            Dim::Viscosity => self.viscosity,
            Dim::Force => self.force,
            Dim::ForcePerLength => self.force / self.length,
            Dim::InverseLength => 1.0 / self.length,
        }
    }

    /// `value` (in file units of `dim`) in SI.
    pub fn si(&self, dim: Dim, value: f64) -> f64 {
        value * self.factor(dim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_units_convert_the_seed_parameters() {
        let u = Units::resolve(&UnitsSpec {
            base: UnitPreset::Seed,
            ..Default::default()
        })
        .unwrap();
        // 0.012 g/(cm s) = 1.2e-3 Pa s; 1 g/cm^3 = 1000 kg/m^3; 8/3 cm/s; 1e-5 ms
        assert!((u.si(Dim::Viscosity, 0.012) - 1.2e-3).abs() < 1e-18);
        assert_eq!(u.si(Dim::Density, 1.0), 1000.0);
        assert!((u.si(Dim::Velocity, 8.0 / 3.0) - 0.08 / 3.0).abs() < 1e-17);
        assert!((u.si(Dim::Time, 1e-5) - 1e-8).abs() < 1e-22);
        assert_eq!(u.si(Dim::Rate, 275.0), 275.0);
    }

    #[test]
    fn velocity_follows_declared_length_and_time() {
        let spec = UnitsSpec {
            length: Some("um".into()),
            time: Some("ms".into()),
            ..Default::default()
        };
        let u = Units::resolve(&spec).unwrap();
        assert!((u.velocity - 1e-3).abs() < 1e-18);
        assert!((u.rate - 1e3).abs() < 1e-9);
    }

    /// Rounding for printing: the float noise of unit conversions goes,
    /// the figures asked for stay, plain notation from 1e-3 to 1e6.
    #[test]
    fn round_sig_drops_float_noise() {
        for (x, digits, want) in [
            (7.999999999999999e-5, 4, "8e-5"),
            (0.0072699999999999996, 6, "0.00727"),
            (275.0, 4, "275"),
            (1.2000000000000001e-3, 4, "0.0012"),
            (1e-8, 4, "1e-8"),
            (-0.09625, 4, "-0.09625"),
            (123456.7, 4, "123500"),
            (2.5e6, 4, "2.5e6"),
            (0.0, 4, "0"),
        ] {
            assert_eq!(round_sig(x, digits), want, "{x:e} to {digits}");
        }
    }

    /// The names follow the spec as the factors do: the seed's preset, and
    /// a velocity and rate made of a declared length and time.
    #[test]
    fn unit_names_follow_the_spec() {
        let seed = UnitNames::of(&UnitsSpec {
            base: UnitPreset::Seed,
            ..Default::default()
        });
        assert_eq!(
            [&seed.length, &seed.time, &seed.velocity, &seed.viscosity],
            ["µm", "ms", "cm/s", "g/(cm s)"]
        );
        let mixed = UnitNames::of(&UnitsSpec {
            length: Some("um".into()),
            time: Some("ms".into()),
            ..Default::default()
        });
        assert_eq!(mixed.velocity, "µm/ms");
        assert_eq!(mixed.rate, "1/ms");
        assert_eq!(mixed.of_dim(Dim::ForcePerLength), "N/µm");
    }

    #[test]
    fn unknown_unit_names_the_field() {
        let spec = UnitsSpec {
            length: Some("furlong".into()),
            ..Default::default()
        };
        let (field, msg) = Units::resolve(&spec).unwrap_err();
        assert_eq!(field, "length");
        assert!(msg.contains("furlong") && msg.contains("\"um\""), "{msg}");
    }
}
