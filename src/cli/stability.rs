//! `idmp stability`: Appendix A's closed forms, checked against a
//! numerically linearised 12×12 system.

use anyhow::Result;

use idmp::stability::{
    StabilityInput, StabilityReport, eigenvalue_mismatch, fixed_point_state, largest_real_part,
    numerical_eigenvalues, sampled_eigenvalues, spectral_radius,
};

/// Prints Appendix A for `input` and checks it numerically.
pub fn run(input: &StabilityInput) -> Result<()> {
    idmp::stability::check_input(input).map_err(super::BadFlag)?;
    let report = StabilityReport::new(*input);
    let at_fp1 = fixed_point_state(report.fp1);
    let numerical = numerical_eigenvalues(input, &at_fp1);
    let growth = largest_real_part(&numerical);
    let sampled = spectral_radius(&sampled_eigenvalues(input, &at_fp1));
    println!(
        "Appendix A for alpha = {}, beta = {}, k = {}, d = {}, a = {}, m = {}",
        input.alpha,
        input.beta,
        input.spring_constant,
        input.rest_length,
        input.goal_separation,
        input.mass
    );
    println!(
        "FP1 (A.3): r_y* = {:.12} (agents at y = ±{:.6} cm): {} (largest real part of the eigenvalues {growth:+.6})",
        report.fp1,
        report.fp1,
        if growth < 0.0 { "stable" } else { "not stable" }
    );
    println!(
        "sampled system (the simulation: semi-implicit Euler, dt = 1 sample) at FP1: {} (spectral radius of the one-sample update {sampled:.6}{})",
        if sampled < 1.0 { "stable" } else { "unstable" },
        if sampled < 1.0 {
            ""
        } else {
            "; sessions oscillate with growing forces or diverge"
        }
    );
    match report.fp2 {
        Some(fp2) => println!("FP2 (A.4): r_y* = {fp2:.12} (unstable)"),
        None => println!("FP2 (A.4): none (a·m·α·β >= 2dk)"),
    }
    println!("(A.5) linearised at FP1, q'' = -w2 q - c q':");
    for o in &report.oscillators {
        let [l1, l2] = o.eigenvalues();
        println!(
            "  {:<4} w2 = {:<14.10} c = {:<6} eigenvalues {:+.6}{:+.6}i, {:+.6}{:+.6}i",
            o.name, o.stiffness, o.damping, l1.re, l1.im, l2.re, l2.im
        );
    }
    println!(
        "critical damping: beta_c^R = {:.10}",
        report.beta_critical_centre
    );
    println!(
        "                  beta_c^y = {:.10} (needs alpha > sqrt(8k/m) = {:.6})",
        report.beta_critical_y, report.alpha_minimum
    );
    println!(
        "                  beta_c^xz = {:.10}",
        report.beta_critical_xz
    );
    let mismatch = eigenvalue_mismatch(&report.eigenvalues(), &numerical);
    println!("numerical 12x12 linearisation at FP1: largest eigenvalue mismatch {mismatch:.3e}");
    if let Some(fp2) = report.fp2 {
        let growth = numerical_eigenvalues(input, &fixed_point_state(fp2))
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max);
        println!("numerical linearisation at FP2: largest real part {growth:+.6} (> 0: unstable)");
    }
    // Central differences err by ~1e-10; at a double (critically damped) root
    // that becomes ~1e-5 in the eigenvalues.
    anyhow::ensure!(
        mismatch < 1e-4,
        "closed forms and numerical linearisation disagree by {mismatch:.3e}"
    );
    Ok(())
}
