//! The equations that recur, each written once. They act on one value
//! (one lane, one coordinate); the kernel ([`super::kernel`]) calls them in
//! lane loops, so they vectorise. Every function evaluates its expression in
//! the order written here, with the multiply-adds fused as each doc comment
//! says (`a.mul_add(b, c)` = a·b + c rounded once): `f64::mul_add` is
//! correctly rounded on every CPU, by a hardware FMA where there is one and
//! exactly in software elsewhere, so the numbers do not depend on the
//! machine, the lane width or the shard (docs/model.md, "Exactness").

/// Eq. (3) integrated: `r = s + (g − s)·progress`, progress = min(n/T, 1);
/// fused: `fma(g − s, progress, s)`.
#[inline(always)]
pub fn goal_ramp(start: f64, goal: f64, progress: f64) -> f64 {
    (goal - start).mul_add(progress, start)
}

/// min(n/T, 1), the progress of the goal ramp of Eq. (3) at sample n.
#[inline(always)]
pub fn ramp_progress(sample: usize, ramp_samples: usize) -> f64 {
    (sample as f64 / ramp_samples as f64).min(1.0)
}

/// Eq. (1) in acceleration form, the DMP's own part:
/// `α(β(r − y) − z) + f`; fused: `fma(α, fma(β, r − y, −z), f)`. Eqs.
/// (9)–(11) add u^A, u^I and F^S/m to it.
#[inline(always)]
pub fn dmp_acceleration(alpha: f64, beta: f64, r: f64, y: f64, z: f64, f: f64) -> f64 {
    alpha.mul_add(beta.mul_add(r - y, -z), f)
}

/// Semi-implicit Euler with dt = 1 sample (docs/model.md §1): the new velocity
/// moves the position. Returns (y, z) after the step.
#[inline(always)]
pub fn integrate(y: f64, z: f64, acceleration: f64) -> (f64, f64) {
    let z = z + acceleration;
    (y + z, z)
}

/// Eq. (8) as a scale on the difference vector: `F^S_P = diff·k(d − L)/L`
/// with L = |diff|. At L = 0 it is NaN (caught as divergence).
#[inline(always)]
pub fn spring_scale(spring_constant: f64, rest_length: f64, length: f64) -> f64 {
    spring_constant * (rest_length - length) / length
}

/// Squared Euclidean length of (x, y, z), summed x, then y, then z; fused:
/// `fma(z, z, fma(y, y, x·x))`. With the differences p − c it is δ² of
/// Eqs. (12)–(13) for a point obstacle at c; with y_P − y_Q it is L² of
/// Eq. (8).
#[inline(always)]
pub fn squared_norm(x: f64, y: f64, z: f64) -> f64 {
    z.mul_add(z, y.mul_add(y, x * x))
}

/// δ of a ball of radius R (docs/model.md §9) from the difference d = p − c:
/// `max(|d| − R, 0)`. With R = 0 it is |d| = √(d²) exactly, the point.
#[inline(always)]
pub fn sphere_distance(d: [f64; 3], radius: f64) -> f64 {
    (squared_norm(d[0], d[1], d[2]).sqrt() - radius).max(0.0)
}

/// δ of an axis-aligned box with half sizes h from d = p − c:
/// `|max(|d| − h, 0)|`, component-wise max, then the Euclidean norm.
#[inline(always)]
pub fn box_distance(d: [f64; 3], half_sizes: [f64; 3]) -> f64 {
    let q: [f64; 3] = std::array::from_fn(|i| (d[i].abs() - half_sizes[i]).max(0.0));
    squared_norm(q[0], q[1], q[2]).sqrt()
}

/// δ of an upright cylinder (axis along z, c at mid-axis) of radius R and
/// half height H from d = p − c: `√(max(ρ − R, 0)² + max(|d_z| − H, 0)²)`,
/// ρ = √(d_x² + d_y²).
#[inline(always)]
pub fn cylinder_distance(d: [f64; 3], radius: f64, half_height: f64) -> f64 {
    let radial = (d[1].mul_add(d[1], d[0] * d[0]).sqrt() - radius).max(0.0);
    let axial = (d[2].abs() - half_height).max(0.0);
    axial.mul_add(axial, radial * radial).sqrt()
}

/// A_T of Eq. (12): 1 when the obstacle is closer than Θ_T, else 0.
#[inline(always)]
pub fn touch(distance: f64, touch_threshold: f64) -> f64 {
    if distance < touch_threshold { 1.0 } else { 0.0 }
}

/// A_V of Eq. (13), reading of docs/model.md: `1 − δ/Θ_V` inside the visual field,
/// 0 outside.
#[inline(always)]
pub fn vision(distance: f64, vision_threshold: f64) -> f64 {
    if distance < vision_threshold {
        1.0 - distance / vision_threshold
    } else {
        0.0
    }
}

/// The first-order filter of Eqs. (14) and (17): `a·u + (1 − a)·input`,
/// with 1 − a passed in (`one_minus_filter`); fused: `fma(a, u, (1 − a)·input)`.
#[inline(always)]
pub fn low_pass(filter: f64, one_minus_filter: f64, u: f64, input: f64) -> f64 {
    filter.mul_add(u, one_minus_filter * input)
}

/// The avoidance drive of Eq. (14): `Γ_T·A_T + Γ_V·A_V`; fused:
/// `fma(Γ_T, A_T, Γ_V·A_V)`.
#[inline(always)]
pub fn avoidance_drive(gamma_touch: f64, touch: f64, gamma_vision: f64, vision: f64) -> f64 {
    gamma_touch.mul_add(touch, gamma_vision * vision)
}

/// The interaction filter of Eq. (17): `a·u^I + (1 − a)·ρ·F`, ρ before
/// this sample's update; fused: `fma(a, u^I, ((1 − a)·ρ)·F)`.
#[inline(always)]
pub fn interaction_filter(
    filter: f64,
    one_minus_filter: f64,
    u: f64,
    interaction_weight: f64,
    force: f64,
) -> f64 {
    filter.mul_add(u, one_minus_filter * interaction_weight * force)
}

/// η of docs/model.md §3.4 from ‖u^A‖: 1 when ‖u^A‖ < ε, else 0.
#[inline(always)]
pub fn inhibition(avoidance_norm: f64, epsilon: f64) -> f64 {
    if avoidance_norm < epsilon { 1.0 } else { 0.0 }
}

/// D of Eq. (15), a dead zone per coordinate (docs/model.md §3.6): `η·Δ` when the
/// coordinate learns and |Δ| > Θ_D, else 0.
#[inline(always)]
pub fn dead_zone_displacement(learns: bool, raw: f64, threshold: f64, eta: f64) -> f64 {
    if learns && raw.abs() > threshold {
        eta * raw
    } else {
        0.0
    }
}

/// The Hebbian change of Eq. (18), per sample, no dt factor: `μ·D·F`,
/// evaluated (μ·D)·F (whether the weights changed is decided on it).
#[inline(always)]
pub fn hebbian_change(learning_rate: f64, displacement: f64, force: f64) -> f64 {
    learning_rate * displacement * force
}

/// Eq. (18) applied: `ρ + μ·D·F`; fused: `fma(μ·D, F, ρ)`.
#[inline(always)]
pub fn hebbian_update(weight: f64, learning_rate: f64, displacement: f64, force: f64) -> f64 {
    (learning_rate * displacement).mul_add(force, weight)
}

/// Eq. (8) for one pair: the spring force on P at `p` from Q at `q`
/// (`F^S_Q = −F^S_P`).
#[inline]
pub fn spring_force(spring_constant: f64, rest_length: f64, p: [f64; 3], q: [f64; 3]) -> [f64; 3] {
    let diff: [f64; 3] = std::array::from_fn(|i| p[i] - q[i]);
    let length = squared_norm(diff[0], diff[1], diff[2]).sqrt();
    let scale = spring_scale(spring_constant, rest_length, length);
    diff.map(|d| d * scale)
}
