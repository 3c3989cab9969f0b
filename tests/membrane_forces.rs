//! The membrane forces are the exact gradients of their energies, and
//! internal forces exert no net force or torque (docs/method.md §3).

mod common;
use common::Rng;

use cellflow::membrane::{area_penalty, bending_force, spring_force};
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
