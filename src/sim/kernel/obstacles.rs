//! Obstacles in lanes: each lane's shape and sizes, and δ folded lane by
//! lane (one shape's loop when the lanes agree).

#![allow(clippy::needless_range_loop)]

use super::*;

/// Shape kinds, as bits of [`LaneObstacle::kinds`].
pub(super) const POINT: u8 = 1;

pub(super) const SPHERE: u8 = 2;

pub(super) const CUBOID: u8 = 4;

pub(super) const CYLINDER: u8 = 8;

/// The bit of `kind` in a lane obstacle's `kinds`.
#[inline(always)]
pub(super) fn kind_bit(kind: ShapeKind) -> u8 {
    match kind {
        ShapeKind::Point => POINT,
        ShapeKind::Sphere => SPHERE,
        ShapeKind::Cuboid => CUBOID,
        ShapeKind::Cylinder => CYLINDER,
    }
}

/// One obstacle slot, per lane (docs/model.md §9).
#[derive(Clone)]
pub(super) struct LaneObstacle<const L: usize> {
    pub(super) centre: [Lanes<L>; DIMENSIONS],
    /// The shape kind of each lane.
    pub(super) kind: [ShapeKind; L],
    /// R of a sphere or cylinder (0 for a point).
    pub(super) radius: Lanes<L>,
    /// h of a box.
    pub(super) half_sizes: [Lanes<L>; DIMENSIONS],
    /// H of a cylinder.
    pub(super) half_height: Lanes<L>,
    /// The kinds present among the lanes (OR of `kind`), so the kernel
    /// takes one shape's loop when the lanes agree.
    pub(super) kinds: u8,
}

impl<const L: usize> LaneObstacle<L> {
    pub(super) fn far_away() -> Self {
        Self {
            centre: [[FAR_AWAY; L]; DIMENSIONS],
            kind: [ShapeKind::Point; L],
            radius: [0.0; L],
            half_sizes: [[0.0; L]; DIMENSIONS],
            half_height: [0.0; L],
            kinds: POINT,
        }
    }

    /// Puts `obstacle` into lane `l`.
    pub(super) fn set(&mut self, l: usize, obstacle: &Obstacle) {
        let (radius, half_sizes, half_height) = match obstacle.shape {
            Shape::Point => (0.0, [0.0; DIMENSIONS], 0.0),
            Shape::Sphere { radius } => (radius, [0.0; DIMENSIONS], 0.0),
            Shape::Cuboid { half_sizes } => (0.0, half_sizes, 0.0),
            Shape::Cylinder {
                radius,
                half_height,
            } => (radius, [0.0; DIMENSIONS], half_height),
        };
        let kind = obstacle.shape.kind();
        for i in 0..DIMENSIONS {
            self.centre[i][l] = obstacle.centre[i];
            self.half_sizes[i][l] = half_sizes[i];
        }
        self.kind[l] = kind;
        self.radius[l] = radius;
        self.half_height[l] = half_height;
        self.kinds = self.kind.iter().fold(0, |k, &x| k | kind_bit(x));
    }

    /// Folds this obstacle's δ (docs/model.md §9) from the positions `p`
    /// into `nearest`, lane by lane: one shape's loop when the lanes agree
    /// (a point is a sphere of radius 0, exactly), else a per-lane choice.
    #[inline(always)]
    pub(super) fn fold_distance(&self, nearest: &mut Lanes<L>, p: &[Lanes<L>; DIMENSIONS]) {
        let round = self.kinds & !(POINT | SPHERE) == 0;
        #[inline(always)]
        fn fold<const L: usize>(
            nearest: &mut Lanes<L>,
            p: &[Lanes<L>; DIMENSIONS],
            centre: &[Lanes<L>; DIMENSIONS],
            distance: impl Fn(usize, [f64; 3]) -> f64,
        ) {
            for l in 0..L {
                let d = [
                    p[0][l] - centre[0][l],
                    p[1][l] - centre[1][l],
                    p[2][l] - centre[2][l],
                ];
                nearest[l] = nearest[l].min(distance(l, d));
            }
        }
        let sphere = |l: usize, d| sphere_distance(d, self.radius[l]);
        let cuboid = |l: usize, d| {
            let h = [
                self.half_sizes[0][l],
                self.half_sizes[1][l],
                self.half_sizes[2][l],
            ];
            box_distance(d, h)
        };
        let cylinder = |l: usize, d| cylinder_distance(d, self.radius[l], self.half_height[l]);
        let c = &self.centre;
        match self.kinds {
            _ if round => fold(nearest, p, c, sphere),
            CUBOID => fold(nearest, p, c, cuboid),
            CYLINDER => fold(nearest, p, c, cylinder),
            // Lanes of different shapes: each lane its own.
            _ => fold(nearest, p, c, |l, d| match self.kind[l] {
                ShapeKind::Point | ShapeKind::Sphere => sphere(l, d),
                ShapeKind::Cuboid => cuboid(l, d),
                ShapeKind::Cylinder => cylinder(l, d),
            }),
        }
    }
}
