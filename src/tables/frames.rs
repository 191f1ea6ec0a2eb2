//! `obstacles.parquet`, `weights.parquet`, `fits.parquet` and
//! `demonstrations.parquet`.

use polars::prelude::*;

use super::TableError;
use super::columns::{self};
use super::rows::push_vector;
use super::sink::{Table, TableSink};
use crate::sim::fit::Fit;
use crate::sim::{COORDINATE_NAMES, DIMENSIONS, Kernels, Obstacle, Shape, Vector3};

/// `obstacles.parquet`: one row per obstacle (index, centre x, y, z in cm,
/// shape and its sizes, null where a size does not apply), so plots can be
/// drawn from tables alone.
pub fn obstacle_frame(obstacles: &[Obstacle]) -> PolarsResult<DataFrame> {
    let mut centre: [Vec<f64>; DIMENSIONS] = Default::default();
    let mut shape = Vec::new();
    let mut radius = Vec::new();
    let mut half_sizes: [Vec<Option<f64>>; DIMENSIONS] = Default::default();
    let mut half_height = Vec::new();
    for o in obstacles {
        push_vector(&mut centre, &o.centre);
        let (r, h, hh) = match o.shape {
            Shape::Point => (None, None, None),
            Shape::Sphere { radius } => (Some(radius), None, None),
            Shape::Cuboid { half_sizes } => (None, Some(half_sizes), None),
            Shape::Cylinder {
                radius,
                half_height,
            } => (Some(radius), None, Some(half_height)),
        };
        shape.push(o.shape.name());
        radius.push(r);
        for (i, column) in half_sizes.iter_mut().enumerate() {
            column.push(h.map(|h| h[i]));
        }
        half_height.push(hh);
    }
    let index: Vec<i64> = (0..obstacles.len() as i64).collect();
    let mut columns = vec![Column::new(columns::OBSTACLE.into(), index)];
    columns.extend(
        columns::OBSTACLE_COORDINATES
            .into_iter()
            .zip(&centre)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    columns.push(Column::new(columns::SHAPE.into(), shape));
    columns.push(Column::new(columns::RADIUS.into(), radius));
    columns.extend(
        columns::HALF_SIZES
            .into_iter()
            .zip(&half_sizes)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    columns.push(Column::new(columns::HALF_HEIGHT.into(), half_height));
    DataFrame::new(obstacles.len(), columns)
}

/// `weights.parquet`: one row per (agent, coordinate, kernel) of fitted
/// weights: centre, width, ω and their source (`demonstration`).
pub fn weights_frame(kernels: &Kernels, fits: &[(&str, &Fit)]) -> PolarsResult<DataFrame> {
    let (mut agent, mut coordinate, mut kernel) = (Vec::new(), Vec::new(), Vec::new());
    let (mut centre, mut width, mut omega) = (Vec::new(), Vec::new(), Vec::new());
    for (name, fit) in fits {
        for (i, c) in fit.coordinates.iter().enumerate() {
            for (k, w) in c.weights.iter().enumerate() {
                agent.push(name.to_string());
                coordinate.push(COORDINATE_NAMES[i]);
                kernel.push(k as i64);
                centre.push(kernels.centres[k]);
                width.push(kernels.widths[k]);
                omega.push(*w);
            }
        }
    }
    let rows = agent.len();
    let source = vec![columns::SOURCE_DEMONSTRATION; rows];
    DataFrame::new(
        rows,
        vec![
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::COORDINATE.into(), coordinate),
            Column::new(columns::KERNEL.into(), kernel),
            Column::new(columns::CENTRE.into(), centre),
            Column::new(columns::WIDTH.into(), width),
            Column::new(columns::OMEGA.into(), omega),
            Column::new(columns::SOURCE.into(), source),
        ],
    )
}

/// `fits.parquet`: one row per (agent, coordinate): RMS and max
/// |y_lone − y_d| in cm and the samples they are taken over.
pub fn fits_frame(fits: &[(&str, &Fit)]) -> PolarsResult<DataFrame> {
    let (mut agent, mut coordinate) = (Vec::new(), Vec::new());
    let (mut rms, mut max, mut samples) = (Vec::new(), Vec::new(), Vec::new());
    for (name, fit) in fits {
        for (i, c) in fit.coordinates.iter().enumerate() {
            agent.push(name.to_string());
            coordinate.push(COORDINATE_NAMES[i]);
            rms.push(c.rms);
            max.push(c.max);
            samples.push(c.samples as i64);
        }
    }
    DataFrame::new(
        agent.len(),
        vec![
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::COORDINATE.into(), coordinate),
            Column::new(columns::RMS_CM.into(), rms),
            Column::new(columns::MAX_CM.into(), max),
            Column::new(columns::SAMPLES.into(), samples),
        ],
    )
}

/// `demonstrations.parquet`: the recorded rows each fitted agent's weights
/// come from (agent, sample, x, y, z in cm), so plots can draw them.
pub fn demonstration_frame(fits: &[(&str, &[Vector3])]) -> PolarsResult<DataFrame> {
    let mut agent = Vec::new();
    let mut sample = Vec::new();
    let mut xyz: [Vec<f64>; DIMENSIONS] = Default::default();
    for (name, rows) in fits {
        for (n, row) in rows.iter().enumerate() {
            agent.push(*name);
            sample.push(n as i64);
            push_vector(&mut xyz, row);
        }
    }
    let mut columns = vec![
        Column::new(columns::AGENT.into(), agent),
        Column::new(columns::SAMPLE.into(), sample),
    ];
    columns.extend(
        columns::OBSTACLE_COORDINATES
            .into_iter()
            .zip(&xyz)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    DataFrame::new(xyz[0].len(), columns)
}

/// Writes the weights and fits tables of `fits` into `sink` (nothing when
/// `fits` is empty).
pub fn write_fit_tables(
    sink: &mut dyn TableSink,
    kernels: &Kernels,
    fits: &[(&str, &Fit)],
    metadata: &[(String, String)],
) -> Result<(), TableError> {
    if fits.is_empty() {
        return Ok(());
    }
    let polars = |table: Table| {
        move |source| TableError::Polars {
            path: table.name().to_string(),
            source,
        }
    };
    sink.write(
        Table::Weights,
        &mut weights_frame(kernels, fits).map_err(polars(Table::Weights))?,
        metadata,
    )?;
    sink.write(
        Table::Fits,
        &mut fits_frame(fits).map_err(polars(Table::Fits))?,
        metadata,
    )
}
