//! Names of the parquet columns, shared by the code that writes the tables
//! and the code that reads them back (merging, summaries, plots).
//!
//! A vector quantity is stored as one column per coordinate, named
//! `{prefix}_{coordinate}`; see [`xyz`].

use crate::sim::{COORDINATE_NAMES, DIMENSIONS};

/// The three column names of the vector quantity `prefix`:
/// `{prefix}_x`, `{prefix}_y`, `{prefix}_z`.
pub fn xyz(prefix: &str) -> [String; DIMENSIONS] {
    COORDINATE_NAMES.map(|c| format!("{prefix}_{c}"))
}

// Keys shared by several tables.

/// Grid cell index of a sweep (`obstacles` of a sweep folder).
pub const CELL: &str = "cell";
/// Session index (`sessions`, `trials`).
pub const SESSION: &str = "session";
/// What drove the agent: dmp, rigid or replay (`sessions`; docs/model.md §10).
pub const KIND: &str = "kind";
/// Agent name, P or Q (every table but `obstacles`).
pub const AGENT: &str = "agent";
/// Trial index, 0 = control (`trials`, `traces`).
pub const TRIAL: &str = "trial";
/// Prefix of the interaction weight ρ (`sessions`: after the final trial;
/// `trials`: after each trial; `traces`: after each sample).
pub const RHO: &str = "rho";

// `sessions.parquet`.

/// Agent status: converged, not_converged or diverged.
pub const STATUS: &str = "status";
/// Learning trials until convergence (null unless converged).
pub const TRIALS_TO_LEARN: &str = "trials_to_learn";
/// Learning trials the session ran.
pub const TRIALS_RUN: &str = "trials_run";
/// Peak spring force of the control trial.
pub const PEAK_FORCE_CONTROL: &str = "peak_force_control";
/// Peak spring force of the final trial.
pub const PEAK_FORCE_FINAL: &str = "peak_force_final";
/// Touch samples of the control trial.
pub const TOUCH_SAMPLES_CONTROL: &str = "touch_samples_control";
/// Touch samples of the final trial.
pub const TOUCH_SAMPLES_FINAL: &str = "touch_samples_final";
/// Trial in which the session diverged.
pub const DIVERGED_TRIAL: &str = "diverged_trial";
/// Sample at which the session diverged.
pub const DIVERGED_SAMPLE: &str = "diverged_sample";
/// Prefix of the per-session start shift (sweeps with a session shift).
pub const SESSION_START_SHIFT: &str = "session_start_shift";
/// Prefix of the per-session goal shift (sweeps with a session shift).
pub const SESSION_GOAL_SHIFT: &str = "session_goal_shift";

// `trials.parquet`.

/// Whether the trial changed the DMP weights.
pub const WEIGHTS_CHANGED: &str = "weights_changed";
/// Peak spring force of the trial.
pub const PEAK_FORCE: &str = "peak_force";
/// Samples touching an obstacle in the trial.
pub const TOUCH_SAMPLES: &str = "touch_samples";
/// Smallest distance to an obstacle (null without obstacles).
pub const MIN_OBSTACLE_DISTANCE: &str = "min_obstacle_distance";
/// Largest absolute displacement D.
pub const MAX_ABS_DISPLACEMENT: &str = "max_abs_displacement";

// `traces.parquet`.

/// Sample index within the trial.
pub const SAMPLE: &str = "sample";
/// Time within the trial, in seconds.
pub const TIME_S: &str = "time_s";
/// Prefix of the position y.
pub const POSITION: &str = "position";
/// Prefix of the planned position y_p.
pub const PLANNED: &str = "planned";
/// Prefix of the spring force F^S.
pub const SPRING_FORCE: &str = "spring_force";
/// Prefix of the displacement D.
pub const DISPLACEMENT: &str = "displacement";
/// Prefix of the force sensor F.
pub const FORCE: &str = "force";
/// Prefix of the avoidance output u^A.
pub const AVOIDANCE: &str = "avoidance";
/// Prefix of the interaction output u^I.
pub const INTERACTION: &str = "interaction";
/// Touch signal A_T.
pub const TOUCH: &str = "touch";
/// η.
pub const ETA: &str = "eta";

// `obstacles.parquet`.

/// Obstacle index.
pub const OBSTACLE: &str = "obstacle";
/// The obstacle's coordinates, one column each (plain `x`, `y`, `z`).
pub const OBSTACLE_COORDINATES: [&str; DIMENSIONS] = COORDINATE_NAMES;
/// The obstacle's shape: point, sphere, box or cylinder (docs/model.md §9).
pub const SHAPE: &str = "shape";
/// R of a sphere or cylinder, cm (null for other shapes).
pub const RADIUS: &str = "radius";
/// Half sizes of a box, cm (null for other shapes).
pub const HALF_SIZES: [&str; DIMENSIONS] = ["half_size_x", "half_size_y", "half_size_z"];
/// H of a cylinder, cm (null for other shapes).
pub const HALF_HEIGHT: &str = "half_height";

// `summary.parquet` (besides the grid axes and `agent`).

/// Sessions in the group.
pub const N: &str = "n";
/// Converged sessions.
pub const N_CONVERGED: &str = "n_converged";
/// Sessions that hit the trial cap.
pub const N_NOT_CONVERGED: &str = "n_not_converged";
/// Diverged sessions.
pub const N_DIVERGED: &str = "n_diverged";
/// n_converged / n.
pub const CONVERGED_FRACTION: &str = "converged_fraction";
/// Mean trials-to-learn over converged sessions.
pub const MEAN: &str = "mean";
/// Standard deviation of trials-to-learn.
pub const SD: &str = "sd";
/// Lower end of the Student-t interval of the mean.
pub const CI_LOW: &str = "ci_low";
/// Upper end of the Student-t interval of the mean.
pub const CI_HIGH: &str = "ci_high";
/// Lower end of the percentile bootstrap interval.
pub const BOOTSTRAP_LOW: &str = "bootstrap_low";
/// Upper end of the percentile bootstrap interval.
pub const BOOTSTRAP_HIGH: &str = "bootstrap_high";
/// Smallest trials-to-learn.
pub const MIN: &str = "min";
/// First quartile of trials-to-learn (type-7 quantile).
pub const Q1: &str = "q1";
/// Median of trials-to-learn (type-7 quantile).
pub const MEDIAN: &str = "median";
/// Third quartile of trials-to-learn (type-7 quantile).
pub const Q3: &str = "q3";
/// Largest trials-to-learn.
pub const MAX: &str = "max";
/// Whether every converged session has the same trials-to-learn (then the
/// intervals of the mean are 0 wide: see [`MODE_SHARE_LOW`]).
pub const ALL_EQUAL: &str = "all_equal";
/// The most frequent trials-to-learn (the smaller of a tie).
pub const MODE: &str = "mode";
/// Share of the converged sessions whose trials-to-learn is the mode.
pub const MODE_SHARE: &str = "mode_share";
/// Lower end of the Clopper–Pearson 95 % interval of that share: an honest
/// bound even when every value is equal.
pub const MODE_SHARE_LOW: &str = "mode_share_low";
/// Upper end of the same interval.
pub const MODE_SHARE_HIGH: &str = "mode_share_high";
/// Half width of the Student-t 95 % interval of the mean, (ci_high − ci_low)/2.
pub const CI_HALF_WIDTH: &str = "ci_half_width";
/// The half width adaptive replicates aimed at: `ci_half_width` of the
/// manifest, or `ci_relative` × |mean| (null without a target).
pub const TARGET_HALF_WIDTH: &str = "target_half_width";
/// Whether both agents of the cell met the target (`ci_half_width` ≤
/// `target_half_width`); the same on both rows of a cell (null without a
/// target). A cell that did not stopped at `max`.
pub const TARGET_MET: &str = "target_met";
/// Mean peak force of the control trial (paired with the final trial's).
pub const MEAN_PEAK_FORCE_CONTROL: &str = "mean_peak_force_control";
/// Mean peak force of the final trial (paired with the control trial's).
pub const MEAN_PEAK_FORCE_FINAL: &str = "mean_peak_force_final";

/// The sessions a summary column is computed over, as the README's summary
/// table and the parquet metadata `idmp.populations` say; None for a column
/// that is not a statistic.
pub fn population(column: &str) -> Option<&'static str> {
    const ALL: &str = "all sessions of the cell";
    const CONVERGED: &str = "converged sessions";
    const NOT_DIVERGED: &str = "sessions that did not diverge (control and final trial both finished), the same for both columns";
    match column {
        N | N_CONVERGED | N_NOT_CONVERGED | N_DIVERGED | CONVERGED_FRACTION => Some(ALL),
        MEAN | SD | CI_LOW | CI_HIGH | BOOTSTRAP_LOW | BOOTSTRAP_HIGH | ALL_EQUAL | MODE
        | MODE_SHARE | MODE_SHARE_LOW | MODE_SHARE_HIGH | MIN | Q1 | MEDIAN | Q3 | MAX => {
            Some(CONVERGED)
        }
        MEAN_PEAK_FORCE_CONTROL | MEAN_PEAK_FORCE_FINAL => Some(NOT_DIVERGED),
        CI_HALF_WIDTH | TARGET_HALF_WIDTH => Some(CONVERGED),
        TARGET_MET => Some("converged sessions of each agent of the cell"),
        _ => None,
    }
}

// `demonstrations.parquet` (runs whose manifest fits a demonstration):
// agent, sample and the recorded position x, y, z (`OBSTACLE_COORDINATES`).

// `weights.parquet` (runs whose manifest fits a demonstration; `idmp fit`).

/// Coordinate name, x, y or z (`weights`, `fits`).
pub const COORDINATE: &str = "coordinate";
/// Kernel index i (`weights`).
pub const KERNEL: &str = "kernel";
/// Kernel centre c_i, normalised time (`weights`).
pub const CENTRE: &str = "centre";
/// Kernel width σ_i, normalised time (`weights`).
pub const WIDTH: &str = "width";
/// The DMP weight ω_i (`weights`).
pub const OMEGA: &str = "omega";
/// Where the weight came from: `demonstration` (`weights`).
pub const SOURCE: &str = "source";
/// The value of [`SOURCE`] for fitted weights.
pub const SOURCE_DEMONSTRATION: &str = "demonstration";

// `fits.parquet`.

/// RMS of |y_lone − y_d| over the fitted samples, cm.
pub const RMS_CM: &str = "rms_cm";
/// Largest |y_lone − y_d|, cm.
pub const MAX_CM: &str = "max_cm";
/// Samples the error is taken over.
pub const SAMPLES: &str = "samples";

// Units (docs/model.md §1), written into every table's parquet metadata as
// `idmp.units`: a JSON object from each column to its unit.

/// Unit of an acceleration term (u^A, u^I, Γ, ε): cm per sample².
pub const UNIT_ACCELERATION: &str = "cm/sample²";

/// The unit of a column idmp writes, or None for a column it does not know
/// (a sweep's axis columns: see [`parameter_unit`]). Quantities have their
/// unit (`cm`, `N`, `s`, …); dimensionless numbers `1`; counts what they count
/// (`trials`, `samples`, `sessions`); labels, indices and flags the empty
/// string.
pub fn unit(column: &str) -> Option<&'static str> {
    let exact = match column {
        CELL | SESSION | KIND | AGENT | TRIAL | STATUS | SAMPLE | OBSTACLE | SHAPE | COORDINATE
        | KERNEL | SOURCE | WEIGHTS_CHANGED | TOUCH | ETA | ALL_EQUAL | TARGET_MET => Some(""),
        TRIALS_TO_LEARN | TRIALS_RUN | DIVERGED_TRIAL => Some("trials"),
        TOUCH_SAMPLES_CONTROL | TOUCH_SAMPLES_FINAL | TOUCH_SAMPLES | DIVERGED_SAMPLE | SAMPLES => {
            Some("samples")
        }
        PEAK_FORCE_CONTROL
        | PEAK_FORCE_FINAL
        | PEAK_FORCE
        | MEAN_PEAK_FORCE_CONTROL
        | MEAN_PEAK_FORCE_FINAL => Some("N"),
        MIN_OBSTACLE_DISTANCE | MAX_ABS_DISPLACEMENT | RADIUS | HALF_HEIGHT | RMS_CM | MAX_CM => {
            Some("cm")
        }
        TIME_S => Some("s"),
        N | N_CONVERGED | N_NOT_CONVERGED | N_DIVERGED => Some("sessions"),
        CONVERGED_FRACTION => Some("1"),
        MEAN | SD | CI_LOW | CI_HIGH | BOOTSTRAP_LOW | BOOTSTRAP_HIGH | MODE | MIN | Q1
        | MEDIAN | Q3 | MAX | CI_HALF_WIDTH | TARGET_HALF_WIDTH => Some("trials"),
        MODE_SHARE | MODE_SHARE_LOW | MODE_SHARE_HIGH => Some("1"),
        CENTRE | WIDTH => Some("1"),
        OMEGA => Some(UNIT_ACCELERATION),
        _ => None,
    };
    if exact.is_some() {
        return exact;
    }
    if OBSTACLE_COORDINATES.contains(&column) || HALF_SIZES.contains(&column) {
        return Some("cm");
    }
    let (prefix, coordinate) = column.rsplit_once('_')?;
    if !crate::sim::COORDINATE_NAMES.contains(&coordinate) {
        return None;
    }
    match prefix {
        POSITION | PLANNED | DISPLACEMENT | SESSION_START_SHIFT | SESSION_GOAL_SHIFT => Some("cm"),
        SPRING_FORCE | FORCE => Some("N"),
        AVOIDANCE | INTERACTION => Some(UNIT_ACCELERATION),
        RHO => Some(UNIT_RHO),
        _ => None,
    }
}

/// Unit of the interaction weight ρ (u^I per newton of F, Eq. 17).
pub const UNIT_RHO: &str = "cm/(sample²·N)";

/// The unit of the manifest field at `path` (a sweep axis: `agents.*.mass`,
/// `obstacles[0].at[1]`), from its last key; the empty string for a field
/// without one (a list of obstacles, a shape, a kind).
pub fn parameter_unit(path: &str) -> &'static str {
    let key = path
        .rsplit('.')
        .map(|segment| segment.split('[').next().unwrap_or(""))
        .find(|key| !key.is_empty() && *key != "*")
        .unwrap_or("");
    match key {
        "alpha" | "beta" | "alpha_xi" => "1/sample",
        "count" => "kernels",
        "alpha_w" | "filter" | "width" | "widths" | "centre" | "centres" | "fraction"
        | "lambda" => "1",
        "ramp_samples" | "trial_samples" => "samples",
        "spring_constant" => "N/cm",
        "rest_length"
        | "touch_threshold"
        | "vision_threshold"
        | "displacement_threshold"
        | "height"
        | "start"
        | "goal"
        | "path"
        | "at"
        | "offset"
        | "radius"
        | "half_sizes"
        | "half_height" => "cm",
        "inhibition_epsilon" | "gamma_touch" | "gamma_vision" | "values" => UNIT_ACCELERATION,
        "mass" => "N·sample²/cm",
        "learning_rate" => "1/(sample²·N²)",
        "max_learning_trials" | "convergence_window" => "trials",
        _ => "",
    }
}
