//! The membrane forces are the exact gradients of their energies,
//! internal forces exert no net force or torque (docs/method.md §3), and
//! their Jacobian–vector products are the forces' exact derivatives
//! (docs/method.md Appendix B.2).

mod common;
use common::Rng;

use cellflow::membrane::{area_penalty, bending_force, spring_force};
use cellflow::membrane::{area_penalty_jvp, bending_force_jvp, spring_force_jvp};
use cellflow::membrane::{regular_polygon, rest_length};
use glam::DVec2;

type Energy = fn(&[DVec2], &mut [DVec2]) -> f64;

const R0: f64 = 2.8e-6;
const N: usize = 76;

fn l0() -> f64 {
    rest_length(N, R0)
}

fn spring(p: &[DVec2], f: &mut [DVec2]) -> f64 {
    spring_force(p, l0(), 5e-8, f)
}
fn bending(p: &[DVec2], f: &mut [DVec2]) -> f64 {
    bending_force(p, 5e-10, f)
}
fn area(p: &[DVec2], f: &mut [DVec2]) -> f64 {
    area_penalty(p, 0.6 * std::f64::consts::PI * R0 * R0, 1e-5, f)
}

/// A circle of N nodes with every node moved by up to `amp` l0 at random.
fn perturbed(rng: &mut Rng, amp: f64) -> Vec<DVec2> {
    regular_polygon(N, R0)
        .into_iter()
        .map(|p| p + DVec2::new(rng.uniform(-amp, amp), rng.uniform(-amp, amp)) * l0())
        .collect()
}

fn check_gradient(name: &str, e: Energy) {
    let mut rng = Rng(0x5eed ^ name.len() as u64);
    for trial in 0..5 {
        let p = perturbed(&mut rng, 0.3);
        let mut f = vec![DVec2::ZERO; N];
        e(&p, &mut f);
        // central differences with step 1e-6 l0: truncation error ~ (1e-6)² relative,
        // round-off ~ 1e-16/1e-6 = 1e-10 relative, both well below the 1e-6 asked for
        let h = 1e-6 * l0();
        let fmax = f.iter().fold(0.0_f64, |m, v| m.max(v.length()));
        let mut worst = 0.0_f64;
        let mut scratch = vec![DVec2::ZERO; N];
        for i in 0..N {
            for d in 0..2 {
                let mut q = p.clone();
                q[i][d] += h;
                let ep = e(&q, &mut scratch);
                q[i][d] -= 2.0 * h;
                let em = e(&q, &mut scratch);
                let fd = -(ep - em) / (2.0 * h);
                worst = worst.max((fd - f[i][d]).abs());
            }
        }
        let rel = worst / fmax;
        println!("{name} trial {trial}: max |F - F_fd| / max |F| = {rel:.2e}");
        assert!(rel < 1e-6, "{name}: relative gradient error {rel:e}");

        // internal forces: no net force, no net torque (about the centroid)
        let net: DVec2 = f.iter().copied().sum();
        let c = cellflow::membrane::centroid(&p);
        let torque: f64 = p.iter().zip(&f).map(|(r, g)| (*r - c).perp_dot(*g)).sum();
        let scale: f64 = f.iter().map(|v| v.length()).sum();
        // exact in exact arithmetic (translation and rotation invariance of
        // the energies): round-off of the sum of N terms
        assert!(net.length() < 1e-12 * scale, "{name}: net force {net:?}");
        assert!(
            torque.abs() < 1e-12 * scale * R0,
            "{name}: net torque {torque:e}"
        );
    }
}

#[test]
fn spring_force_is_minus_energy_gradient() {
    check_gradient("spring", spring);
}

#[test]
fn bending_force_is_minus_energy_gradient() {
    check_gradient("bending", bending);
}

#[test]
fn area_penalty_is_minus_energy_gradient() {
    check_gradient("area", area);
}

#[test]
fn energies_vanish_at_their_rest_state() {
    let p = regular_polygon(N, R0);
    let mut f = vec![DVec2::ZERO; N];
    // a regular N-gon has every spring at rest length
    assert!(spring(&p, &mut f) < 1e-30);
    // and a known bending energy: N turning angles of 2π/N
    let eb = bending(&p, &mut f);
    let expected = 0.5 * 5e-10 * N as f64 * (std::f64::consts::PI / N as f64).tan().powi(2);
    assert!(
        (eb - expected).abs() < 1e-12 * expected,
        "{eb} vs {expected}"
    );
}

type Jvp = fn(&[DVec2], &[DVec2], &mut [DVec2]);

fn spring_jvp(p: &[DVec2], v: &[DVec2], out: &mut [DVec2]) {
    spring_force_jvp(p, l0(), 5e-8, v, out)
}
fn bending_jvp(p: &[DVec2], v: &[DVec2], out: &mut [DVec2]) {
    bending_force_jvp(p, 5e-10, v, out)
}
fn area_jvp(p: &[DVec2], v: &[DVec2], out: &mut [DVec2]) {
    area_penalty_jvp(p, 0.6 * std::f64::consts::PI * R0 * R0, 1e-5, v, out)
}

/// (∂F/∂r) v against the central difference (F(r + εv) − F(r − εv))/(2ε),
/// on perturbed circles (nodes moved by up to 0.3 l0, so every spring is
/// stretched or compressed and every joint bent) along random directions
/// v of unit size per node, to 1e-6 of the largest |δF|. ε = 1e-5 l0:
/// truncation ~ (1e-5)² relative, round-off ~ 1e-16/1e-5 = 1e-11 relative.
/// A JVP that drops one term (the e eᵀ part of a spring, the variation of
/// t or of d in the bending, δk or δ∂s in the area) is off by O(1).
fn check_jvp(name: &str, force: Energy, jvp: Jvp) {
    let mut rng = Rng(0x1ac0b ^ name.len() as u64);
    for trial in 0..5 {
        let p = perturbed(&mut rng, 0.3);
        let v: Vec<DVec2> = (0..N)
            .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
            .collect();
        let eps = 1e-5 * l0();
        let at = |s: f64| {
            let q: Vec<DVec2> = p.iter().zip(&v).map(|(p, v)| *p + *v * s).collect();
            let mut f = vec![DVec2::ZERO; N];
            force(&q, &mut f);
            f
        };
        let (fp, fm) = (at(eps), at(-eps));
        let mut dv = vec![DVec2::ZERO; N];
        jvp(&p, &v, &mut dv);
        let scale = dv.iter().fold(0.0_f64, |m, x| m.max(x.length()));
        let worst = (0..N)
            .map(|i| ((fp[i] - fm[i]) / (2.0 * eps) - dv[i]).length())
            .fold(0.0_f64, f64::max);
        let rel = worst / scale;
        println!("{name} trial {trial}: max |JVP - central difference| / max |JVP| = {rel:.2e}");
        assert!(
            scale > 0.0 && rel < 1e-6,
            "{name}: relative JVP error {rel:e}"
        );
    }
}

#[test]
fn spring_jvp_is_the_force_derivative() {
    check_jvp("spring", spring, spring_jvp);
}

#[test]
fn bending_jvp_is_the_force_derivative() {
    check_jvp("bending", bending, bending_jvp);
}

#[test]
fn area_jvp_is_the_force_derivative() {
    check_jvp("area", area, area_jvp);
}
