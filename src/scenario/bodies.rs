//! The bodies, resolved: each cell's rest shape generated (once per distinct
//! set of parameters) and placed, cell arrays laid out from their seed,
//! compound vesicles filled with their particle; every body checked to lie
//! inside the domain.

use std::collections::BTreeMap;

use glam::DVec2;

use super::doc::FieldPath;
use super::locate::{Locator, check, positive, root};
use super::schema::{BodySpec, ShapeSpec};
use crate::components::{Material, ParticleShape};
use crate::error::ScenarioError;
use crate::membrane::ShapeCache;
use crate::resources::Domain;
use crate::setup::{Body, CellSetup, ParticleSetup};
use crate::units::{Dim, Units};

/// The most nodes one cell may have.
const MAX_NODES: usize = 100_000;

/// Every body of the file, in order: a `CellArray` gives its cells, a
/// `CompoundVesicle` its cell then its particle.
pub(super) fn resolve_bodies(
    specs: &[BodySpec],
    domain: &Domain,
    materials: &BTreeMap<String, Material>,
    loc: &Locator,
    u: &Units,
) -> Result<Vec<Body>, ScenarioError> {
    let p = root();
    let mut shapes = ShapeCache::default();
    let mut bodies = Vec::new();
    for (i, b) in specs.iter().enumerate() {
        let bp = p.clone().key("bodies").index(i);
        let mut ctx = BodyCtx {
            loc,
            units: u,
            domain,
            materials,
            shapes: &mut shapes,
            path: bp.clone(),
        };
        match b {
            BodySpec::Cell {
                material,
                radius,
                nodes,
                swelling_ratio,
                centre,
                angle,
                stretch,
            } => {
                let cell = ctx.cell(
                    material,
                    *radius,
                    *nodes,
                    *swelling_ratio,
                    *centre,
                    *angle,
                    *stretch,
                )?;
                bodies.push(Body::Cell(cell));
            }
            BodySpec::CellArray {
                material,
                radius,
                nodes,
                swelling_ratio,
                region,
                rows,
                columns,
                count,
                jitter,
                angle_jitter,
                seed,
            } => {
                bodies.extend(ctx.cell_array(
                    material,
                    radius,
                    nodes,
                    swelling_ratio,
                    region,
                    rows,
                    columns,
                    count,
                    jitter,
                    angle_jitter,
                    seed,
                )?);
            }
            BodySpec::Particle {
                shape,
                centre,
                angle,
                density,
            } => {
                let particle = ctx.particle(shape, *centre, *angle, *density, "shape")?;
                bodies.push(Body::Particle(particle));
            }
            BodySpec::CompoundVesicle {
                material,
                radius,
                nodes,
                swelling_ratio,
                filling_fraction,
                centre,
                angle,
                particle_density,
            } => {
                bodies.extend(ctx.compound_vesicle(
                    material,
                    radius,
                    nodes,
                    swelling_ratio,
                    filling_fraction,
                    centre,
                    angle,
                    particle_density,
                )?);
            }
        }
    }
    Ok(bodies)
}

/// SplitMix64 (Steele, Lea & Flood 2014): the seeded draws of generated
/// placements (and of the tests' random inputs). The same seed gives the
/// same draws on every machine.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The cells of a `CellArray`: (slot index, centre, angle), in slot order
/// (row by row from the lower left). The slots that get a cell are the first
/// `count` of a Fisher–Yates shuffle; then each cell draws its angle in
/// ±`angle_jitter` and its offset in ±`offset` from its slot's centre.
#[allow(clippy::too_many_arguments)]
fn cell_array_placement(
    rows: usize,
    columns: usize,
    count: usize,
    lo: DVec2,
    slot: DVec2,
    offset: DVec2,
    angle_jitter: f64,
    seed: u64,
) -> Vec<(usize, DVec2, f64)> {
    let mut rng = SplitMix(seed);
    let mut order: Vec<usize> = (0..rows * columns).collect();
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let mut chosen = order[..count].to_vec();
    chosen.sort_unstable();
    chosen
        .into_iter()
        .map(|k| {
            let (i, j) = (k % columns, k / columns);
            let angle = angle_jitter * rng.uniform(-1.0, 1.0);
            let d = DVec2::new(
                offset.x * rng.uniform(-1.0, 1.0),
                offset.y * rng.uniform(-1.0, 1.0),
            );
            let centre = lo + slot * DVec2::new(i as f64 + 0.5, j as f64 + 0.5) + d;
            (k, centre, angle)
        })
        .collect()
}

/// What resolving a body needs.
struct BodyCtx<'a> {
    loc: &'a Locator<'a>,
    units: &'a Units,
    domain: &'a Domain,
    materials: &'a BTreeMap<String, Material>,
    shapes: &'a mut ShapeCache,
    /// The body's path, `bodies[i]`.
    path: FieldPath,
}

impl BodyCtx<'_> {
    /// The cells of a `CellArray` (file units), in slot order, checked to
    /// fit their slots.
    #[allow(clippy::too_many_arguments)]
    fn cell_array(
        &mut self,
        material: &str,
        radius: &f64,
        nodes: &usize,
        swelling_ratio: &f64,
        region: &(DVec2, DVec2),
        rows: &usize,
        columns: &usize,
        count: &Option<usize>,
        jitter: &f64,
        angle_jitter: &f64,
        seed: &u64,
    ) -> Result<Vec<Body>, ScenarioError> {
        let (loc, u, bp) = (self.loc, self.units, self.path.clone());
        let mut out = Vec::new();
        let slots = rows * columns;
        let count = count.unwrap_or(slots);
        check(
            *rows >= 1 && *columns >= 1 && count >= 1 && count <= slots,
            loc,
            bp.clone().key("count"),
            || format!("expected 1 to rows x columns = {slots} cells, got {count}"),
        )?;
        check(
            (0.0..=1.0).contains(jitter),
            loc,
            bp.clone().key("jitter"),
            || format!("expected a jitter in [0, 1], got {jitter}"),
        )?;
        check(
            angle_jitter.is_finite() && *angle_jitter >= 0.0,
            loc,
            bp.clone().key("angle_jitter"),
            || format!("expected a non-negative angle, got {angle_jitter}"),
        )?;
        let (lo, hi) = *region;
        check(
            hi.x > lo.x && hi.y > lo.y,
            loc,
            bp.clone().key("region"),
            || "expected ((x0, y0), (x1, y1)) with x1 > x0 and y1 > y0".into(),
        )?;
        // the rest shape's extent (file units), turned by up to angle_jitter
        let probe = self.cell(
            material,
            *radius,
            *nodes,
            *swelling_ratio,
            (lo + hi) * 0.5,
            0.0,
            (1.0, 1.0),
        )?;
        let extent = probe
            .rest_shape
            .nodes
            .iter()
            .fold(DVec2::ZERO, |m, q| m.max(q.abs()))
            * 2.0
            / u.length;
        let (c, sn) = (
            angle_jitter.min(std::f64::consts::FRAC_PI_2).cos(),
            angle_jitter.min(std::f64::consts::FRAC_PI_2).sin(),
        );
        let turned = DVec2::new(extent.x * c + extent.y * sn, extent.x * sn + extent.y * c);
        let slot = (hi - lo) / DVec2::new(*columns as f64, *rows as f64);
        let margin = (slot - turned) * 0.5;
        check(
            margin.x >= 0.0 && margin.y >= 0.0,
            loc,
            bp.clone().key("region"),
            || {
                format!(
                    "the slots are {:.3} x {:.3} but a cell (turned by up to angle_jitter) needs {:.3} x {:.3}: use fewer rows or columns, a larger region or a smaller angle_jitter",
                    slot.x, slot.y, turned.x, turned.y
                )
            },
        )?;
        for (k, centre, angle) in cell_array_placement(
            *rows,
            *columns,
            count,
            lo,
            slot,
            margin * *jitter,
            *angle_jitter,
            *seed,
        ) {
            self.path = bp.clone().key("cells").index(k);
            let cell = self.cell(
                material,
                *radius,
                *nodes,
                *swelling_ratio,
                centre,
                angle,
                (1.0, 1.0),
            )?;
            out.push(Body::Cell(cell));
        }
        Ok(out)
    }

    /// A `CompoundVesicle`: its cell, then the disk inside it filling
    /// `filling_fraction` of the enclosed area.
    #[allow(clippy::too_many_arguments)]
    fn compound_vesicle(
        &mut self,
        material: &str,
        radius: &f64,
        nodes: &usize,
        swelling_ratio: &f64,
        filling_fraction: &f64,
        centre: &DVec2,
        angle: &f64,
        particle_density: &Option<f64>,
    ) -> Result<Vec<Body>, ScenarioError> {
        let (loc, u, domain, bp) = (self.loc, self.units, self.domain, self.path.clone());
        let mut out = Vec::new();
        check(
            filling_fraction.is_finite() && *filling_fraction > 0.0 && *filling_fraction < 0.9,
            loc,
            bp.clone().key("filling_fraction"),
            || format!("expected a filling fraction in (0, 0.9), got {filling_fraction}"),
        )?;
        let cell = self.cell(
            material,
            *radius,
            *nodes,
            *swelling_ratio,
            *centre,
            *angle,
            (1.0, 1.0),
        )?;
        // the disk of area φ times the membrane's enclosed (target) area, in file units
        let a = (filling_fraction * cell.rest_shape.target_area / std::f64::consts::PI).sqrt()
            / u.length;
        let shape = ShapeSpec::Disk { radius: a };
        let particle =
            self.particle(&shape, *centre, 0.0, *particle_density, "filling_fraction")?;
        let gap = cell
            .positions
            .iter()
            .map(|x| (*x - particle.centre).length())
            .fold(f64::MAX, f64::min)
            - a * u.length;
        check(
            gap > 2.0 * domain.h,
            loc,
            bp.clone().key("filling_fraction"),
            || {
                format!(
                    "the particle (radius {:.4e} m) comes within {gap:.3e} m of the membrane; expected more than 2h = {:.3e} m",
                    a * u.length,
                    2.0 * domain.h
                )
            },
        )?;
        out.push(Body::Cell(cell));
        out.push(Body::Particle(particle));
        Ok(out)
    }

    /// A cell from its spec fields (file units): its rest shape placed at
    /// `centre`, rotated by `angle`, scaled by `stretch` along its own axes.
    #[allow(clippy::too_many_arguments)]
    fn cell(
        &mut self,
        material: &str,
        radius: f64,
        nodes: usize,
        swelling_ratio: f64,
        centre: DVec2,
        angle: f64,
        stretch: (f64, f64),
    ) -> Result<CellSetup, ScenarioError> {
        let (loc, u, bp) = (self.loc, self.units, &self.path);
        let mat = *self.materials.get(material).ok_or_else(|| {
            let known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
            loc.at(
                &bp.clone().key("material"),
                format!(
                    "unknown material \"{material}\"; defined: {}",
                    if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    }
                ),
            )
        })?;
        positive(radius, loc, bp.clone().key("radius"))?;
        // 100 000 nodes resolve a cell far below any grid this engine runs
        check(
            (8..=MAX_NODES).contains(&nodes),
            loc,
            bp.clone().key("nodes"),
            || format!("expected 8 to {MAX_NODES} nodes, got {nodes}"),
        )?;
        check(
            swelling_ratio.is_finite() && swelling_ratio > 0.0 && swelling_ratio <= 1.0,
            loc,
            bp.clone().key("swelling_ratio"),
            || format!("expected a swelling ratio in (0, 1], got {swelling_ratio}"),
        )?;
        let r0 = radius * u.length;
        let shape = self.shapes.get(nodes, r0, swelling_ratio, &mat).clone();
        let c = centre * u.length;
        let rot = DVec2::from_angle(angle);
        for (k, x) in [stretch.0, stretch.1].into_iter().enumerate() {
            positive(x, loc, bp.clone().key("stretch").index(k))?;
        }
        let stretch = DVec2::new(stretch.0, stretch.1);
        let positions: Vec<DVec2> = shape
            .nodes
            .iter()
            .map(|q| c + rot.rotate(*q * stretch))
            .collect();
        check_inside(
            self.domain,
            &positions,
            loc,
            bp.clone().key("centre"),
            "cell",
        )?;
        Ok(CellSetup {
            material_name: material.to_string(),
            material: mat,
            radius: r0,
            nodes,
            swelling_ratio,
            centre: c,
            angle,
            rest_shape: shape,
            positions,
        })
    }

    /// A rigid particle from its spec fields (file units); `shape_field`
    /// names the field a bad shape is reported at.
    fn particle(
        &mut self,
        shape: &ShapeSpec,
        centre: DVec2,
        angle: f64,
        density: Option<f64>,
        shape_field: &str,
    ) -> Result<ParticleSetup, ScenarioError> {
        let (loc, u, bp) = (self.loc, self.units, &self.path);
        let sp = bp.clone().key(shape_field);
        let shape = match *shape {
            ShapeSpec::Disk { radius } => {
                positive(radius, loc, sp.clone().key("radius"))?;
                ParticleShape::Disk {
                    radius: radius * u.length,
                }
            }
            ShapeSpec::Ellipse {
                semi_major,
                semi_minor,
            } => {
                positive(semi_major, loc, sp.clone().key("semi_major"))?;
                positive(semi_minor, loc, sp.clone().key("semi_minor"))?;
                ParticleShape::Ellipse {
                    semi_major: semi_major * u.length,
                    semi_minor: semi_minor * u.length,
                }
            }
        };
        let c = centre * u.length;
        check_inside(
            self.domain,
            &shape.outline(c, angle, 64),
            loc,
            bp.clone().key("centre"),
            "particle",
        )?;
        let density = match density {
            Some(d) => {
                positive(d, loc, bp.clone().key("density"))?;
                u.si(Dim::Density, d)
            }
            None => 1000.0,
        };
        Ok(ParticleSetup {
            shape,
            centre: c,
            angle,
            density,
        })
    }
}

/// Refuses a body (`what`) with a point outside the domain.
fn check_inside(
    domain: &Domain,
    pts: &[DVec2],
    loc: &Locator,
    path: FieldPath,
    what: &str,
) -> Result<(), ScenarioError> {
    let lo = domain.origin;
    let hi = domain.origin + domain.size;
    check(pts.iter().all(|q| domain.contains(*q)), loc, path, || {
        format!(
            "the {what} reaches outside the domain [{:.4e}, {:.4e}] x [{:.4e}, {:.4e}] m; expected it fully inside",
            lo.x, hi.x, lo.y, hi.y
        )
    })
}

/// Largest stable forward-Euler step of free-draining membranes: 2γ/λ_max,
/// with λ_max bounded by the spring (4 k_l/l0²), bending (16 k_b/l0², from
/// tan²(θ/2) ≈ θ²/4 and θ ≈ (δ_{i−1} − 2δ_i + δ_{i+1})/l0) and area
/// (k_s N l0²/se²) Hessians.
pub(super) fn free_draining_limit(bodies: &[Body], drag: f64) -> Option<f64> {
    bodies
        .iter()
        .filter_map(|b| match b {
            Body::Cell(c) => {
                let l0 = c.rest_shape.rest_length;
                let se = c.rest_shape.target_area;
                let m = &c.material;
                let lam = 4.0 * m.stretch_stiffness / (l0 * l0)
                    + 16.0 * m.bending_stiffness / (l0 * l0)
                    + m.area_stiffness * c.nodes as f64 * l0 * l0 / (se * se);
                Some(2.0 * drag / lam)
            }
            Body::Particle(_) => None,
        })
        .reduce(f64::min)
}

/// The factor of [`immersed_boundary_limit`], fitted: the tank-treading
/// cell (N = 76, R0 = 2.8 µm, the seed's kl and kb, µ = 1.2 mPa·s,
/// h = 0.125 µm) runs at Δt = 2e-5 ms and blows up within 150 steps at
/// 4e-5 ms (VALIDATION.md); 17 puts its estimate at 2.8e-5 ms, between the
/// two. It agrees with the other two measurements there: kl cut tenfold
/// runs at 4e-5 ms (estimate 1.7e-4), kb cut tenfold still blows up (3.0e-5).
const IB_LIMIT_FACTOR: f64 = 17.0;

/// Estimated largest stable step of membranes coupled explicitly to a
/// viscous fluid (Stokes or Navier–Stokes, the forces taken at the start of
/// the step): 2/ω with ω the relaxation rate of the fastest mode the grid
/// resolves, wavenumber q = π/h, of a membrane of stretching modulus k_l/l0
/// and bending modulus k_b l0/4 under the 2D Stokes mobility 1/(4µq):
/// ω = π k_l/(4 µ h l0) + π³ k_b l0/(16 µ h³); times [`IB_LIMIT_FACTOR`],
/// fitted to a measured blow-up (the kernel's smoothing slows the fastest
/// modes). An estimate: a step past it is warned about, not refused.
pub(super) fn immersed_boundary_limit(bodies: &[Body], viscosity: f64, h: f64) -> Option<f64> {
    use std::f64::consts::PI;
    bodies
        .iter()
        .filter_map(|b| match b {
            Body::Cell(c) => {
                let l0 = c.rest_shape.rest_length;
                let m = &c.material;
                let rate = PI * m.stretch_stiffness / (4.0 * viscosity * h * l0)
                    + PI.powi(3) * m.bending_stiffness * l0 / (16.0 * viscosity * h.powi(3));
                (rate > 0.0).then(|| IB_LIMIT_FACTOR * 2.0 / rate)
            }
            Body::Particle(_) => None,
        })
        .reduce(f64::min)
}
