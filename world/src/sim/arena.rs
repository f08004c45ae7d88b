//! The static arena: boxes, floor colours, targets and nest, compiled from a scenario for fast
//! queries.

use std::sync::Arc;

use crate::sim::floor::FloorImage;
use crate::sim::geometry::{BoxIndex, CylinderGeom, RobotShape};
use crate::sim::scenario::{BoxSpec, CylinderSpec, FloorRect, Scenario, TargetSpec};

/// What a compiled box index depends on: the floor's bounds and each box's placement and
/// height. Kept beside anything built from the arena's boxes, so that a box added or moved
/// between ticks (`Arena::add_box`, or a test editing `boxes`) is noticed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layout {
    bounds: [f64; 4],
    boxes: Vec<BoxSpec>,
}

impl Layout {
    pub fn of(arena: &Arena) -> Layout {
        Layout {
            bounds: [arena.min[0], arena.min[1], arena.max[0], arena.max[1]],
            boxes: arena.boxes.clone(),
        }
    }

    /// Whether `arena` is still laid out as when this was taken (without allocating).
    pub fn matches(&self, arena: &Arena) -> bool {
        self.bounds == [arena.min[0], arena.min[1], arena.max[0], arena.max[1]]
            && self.boxes == arena.boxes
    }
}

pub struct Arena {
    pub min: [f64; 2],
    pub max: [f64; 2],
    /// The scenario's boxes (and any added since).
    pub boxes: Vec<BoxSpec>,
    /// The scenario's cylinders, ready for ray and contact queries. Few, and fixed for a
    /// run: every query that reads them checks the whole list, and one without any skips
    /// them once.
    pub cylinders: Vec<CylinderGeom>,
    pub floor_background: f64,
    /// Painted rectangles, bounds included; a later one is painted over an earlier one.
    pub floor_rects: Vec<FloorRect>,
    /// The scenario's decoded floor image, which replaces the background and rectangles.
    pub floor_image: Option<Arc<FloorImage>>,
    /// Discs; a point is on one when its squared distance to the centre is below radius^2.
    pub targets: Vec<TargetSpec>,
}

impl Arena {
    pub fn new(scenario: &Scenario) -> Arena {
        Arena {
            min: scenario.arena.min,
            max: scenario.arena.max,
            boxes: scenario.arena.boxes.clone(),
            cylinders: scenario
                .arena
                .cylinders
                .iter()
                .map(CylinderSpec::geom)
                .collect(),
            floor_background: scenario.floor.background,
            floor_rects: scenario.floor.rects.clone(),
            floor_image: scenario.floor.decoded.clone(),
            targets: scenario.targets.clone(),
        }
    }

    /// Adds a box after construction (fault scenarios, hand-placed test cases). Ray queries
    /// notice it on their next tick: the sensors rebuild their box index whenever
    /// `boxes` changes.
    pub fn add_box(&mut self, spec: BoxSpec) {
        self.boxes.push(spec);
    }

    /// Paints `rect` over the floor, topmost: how loop functions colour it. The ground
    /// sensors read it from their next sensing on.
    pub fn paint(&mut self, rect: FloorRect) {
        self.floor_rects.push(rect);
    }

    /// The boxes prepared for ray and contact queries, each cell's list complete within
    /// `reach` of any point in the cell.
    pub fn box_index(&self, reach: f64) -> BoxIndex {
        let geoms = self.boxes.iter().map(BoxSpec::geom).collect();
        BoxIndex::new(geoms, self.min.into(), self.max.into(), reach)
    }

    /// Grey level of the floor at a point: 0 black, 1 white. Targets lie on top of everything,
    /// then the rectangles, the last one topmost, then the background, as the landmarks loop
    /// functions paint it; or, under an image floor, the image's pixel there, as ARGoS maps it
    /// (`FloorImage::reading`).
    pub fn grey_at(&self, x: f64, y: f64) -> f64 {
        for t in &self.targets {
            let dx = x - t.centre[0];
            let dy = y - t.centre[1];
            if dx * dx + dy * dy < t.radius * t.radius {
                return t.grey;
            }
        }
        if let Some(image) = &self.floor_image {
            let size = [self.max[0] - self.min[0], self.max[1] - self.min[1]];
            return image.reading(size, x, y);
        }
        for r in self.floor_rects.iter().rev() {
            if x >= r.min[0] && x <= r.max[0] && y >= r.min[1] && y <= r.max[1] {
                return r.grey;
            }
        }
        self.floor_background
    }
}

/// The foot-bot's solid outline as the scenario gives it.
pub fn robot_shape(s: &Scenario) -> RobotShape {
    RobotShape {
        radius: s.robots.body_radius,
        gripper_radius: s.robots.gripper_radius,
        height: s.robots.body_height,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_levels_of_the_landmarks_floor() {
        let s = Scenario::default_landmarks();
        let a = Arena::new(&s);
        assert_eq!(a.boxes.len(), 17);
        let nest = 0.898039275524663;
        assert_eq!(a.grey_at(0.0, -3.0), nest);
        // Nest bounds are inclusive.
        assert_eq!(a.grey_at(2.0, -1.0), nest);
        assert_eq!(a.grey_at(-2.0, -5.0), nest);
        assert_eq!(a.grey_at(0.0, -0.999), 1.0);
        // Target discs are strict.
        assert_eq!(a.grey_at(-3.5, -4.5), 0.0);
        assert_eq!(a.grey_at(-3.5 + 0.299, -4.5), 0.0);
        assert_eq!(a.grey_at(1.0 + 0.3, 4.5), 1.0);
        assert_eq!(a.grey_at(0.0, 0.0), 1.0);
    }

    #[test]
    fn later_rects_paint_over_earlier_ones_and_targets_over_rects() {
        let mut s = Scenario::default_landmarks();
        s.floor.rects.push(FloorRect {
            name: "patch".into(),
            min: [-1.0, -4.0],
            max: [0.0, -3.0],
            grey: 0.5,
        });
        s.targets.push(TargetSpec {
            centre: [-0.5, -3.5],
            radius: 0.1,
            grey: 0.25,
        });
        let a = Arena::new(&s);
        assert_eq!(a.grey_at(-0.9, -3.9), 0.5);
        assert_eq!(a.grey_at(-0.5, -3.5), 0.25);
        assert_eq!(a.grey_at(1.0, -2.0), 0.898039275524663);
    }

    #[test]
    fn added_boxes_are_kept() {
        let s = Scenario::default_landmarks();
        let mut a = Arena::new(&s);
        a.add_box(BoxSpec {
            name: "extra".into(),
            centre: [0.0, 0.0],
            size: [0.2, 0.4],
            yaw_deg: 90.0,
            height: 0.5,
            movable: false,
            mass: None,
        });
        assert_eq!(a.boxes.len(), 18);
        let o = &a.boxes[17];
        assert_eq!(o.half_extents(), [0.1, 0.2]);
        assert!((o.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let index = a.box_index(1.0);
        assert!(index.candidates(&[0.5, 0.0].into()).contains(&17));
    }
}
