//! An SVG picture of the world at one tick, as the chain study sees it: robots coloured by
//! their reported state, the chain's links, and its figures in the legend.
//!
//! Hand-written SVG text, no drawing crate: the picture is a handful of shapes, and plain
//! text keeps it diffable and free of dependencies. The arena is drawn in world coordinates
//! inside one group whose transform scales metres to pixels and flips y, so north is up
//! and a box's yaw is a plain counter-clockwise `rotate`; labels are drawn outside that
//! group so they are not mirrored. Every robot is one `<circle class="robot ...">`, which
//! is what tools and tests count.

use std::fmt::Write;

use protocol::state_code;

use crate::World;
use crate::experiment::chain::{Metrics, chain_links};
use crate::sim::arena::Arena;
use crate::sim::body::{Body, Liveness};
use crate::sim::scenario::Scenario;

/// Pixels per metre.
const SCALE: f64 = 80.0;
const MARGIN: f64 = 20.0;
const LEGEND_WIDTH: f64 = 230.0;
const FAILED_FILL: &str = "#7f7f7f";

/// Fill colour for a reported controller state.
fn state_colour(code: u8) -> &'static str {
    match code {
        state_code::EXIT_NEST => "#a6cee3",
        state_code::SPOT_REACHED => "#e31a1c",
        state_code::CHAIN_END => "#ff7f00",
        state_code::CHAIN_MEMBER => "#33a02c",
        state_code::CHAIN_JUNCTION => "#6a3d9a",
        state_code::CHAIN_FOLLOWING => "#1f78b4",
        state_code::ATTACHING => "#b15928",
        state_code::EXPLORER => "#f0e442",
        _ => "#ffffff",
    }
}

fn grey(level: f64) -> String {
    let v = (level.clamp(0.0, 1.0) * 255.0).round() as u8;
    format!("#{v:02x}{v:02x}{v:02x}")
}

/// Text safe inside an element or an attribute.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn tick_or_dash(t: Option<u64>) -> String {
    t.map_or_else(|| "-".to_string(), |t| t.to_string())
}

/// The world as it stands: with the chain study's states, links and figures when that is
/// the run's experiment, the bare arena and robots otherwise.
pub fn render(world: &World) -> String {
    let chain = world.experiment().chain();
    let none = Metrics::default();
    render_parts(
        world.scenario(),
        world.arena(),
        world.bodies(),
        chain.map_or(&[][..], |c| c.states()),
        chain.map_or(&[][..], |c| c.in_chain()),
        world.tick(),
        chain.map_or(&none, |c| c.metrics()),
    )
}

/// The picture from its parts, for callers that hold them without a `World` (replays).
/// `states` and `in_chain` may be shorter than `bodies` (missing entries draw as unknown
/// and not in chain).
pub fn render_parts(
    scenario: &Scenario,
    arena: &Arena,
    bodies: &[Body],
    states: &[u8],
    in_chain: &[bool],
    tick: u64,
    metrics: &Metrics,
) -> String {
    let [x0, y0] = arena.min;
    let [x1, y1] = arena.max;
    let width = (x1 - x0) * SCALE + 2.0 * MARGIN;
    let height = (y1 - y0) * SCALE + 2.0 * MARGIN;
    let total_w = width + LEGEND_WIDTH;
    let total_h = height.max(420.0);
    let r = scenario.robots.body_radius;
    let g = scenario.robots.gripper_radius;
    // `write!` into a String cannot fail; the results are ignored for that reason.
    let mut s = String::with_capacity(16 * 1024 + bodies.len() * 400);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0}" height="{total_h:.0}" viewBox="0 0 {total_w:.0} {total_h:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        s,
        "<title>{} at tick {tick}</title>",
        escape(&scenario.name)
    );
    let _ = writeln!(
        s,
        r##"<rect x="0" y="0" width="{total_w:.0}" height="{total_h:.0}" fill="#e8e8e8"/>"##
    );
    // World group: metres in, pixels out, y up.
    let _ = writeln!(
        s,
        r#"<g transform="matrix({SCALE} 0 0 {neg} {tx:.4} {ty:.4})">"#,
        neg = -SCALE,
        tx = MARGIN - SCALE * x0,
        ty = MARGIN + SCALE * y1,
    );
    let _ = writeln!(
        s,
        r#"<rect class="floor" x="{x0}" y="{y0}" width="{w}" height="{h}" fill="{fill}"/>"#,
        w = x1 - x0,
        h = y1 - y0,
        fill = grey(scenario.floor.background),
    );
    for rect in &scenario.floor.rects {
        let _ = writeln!(
            s,
            r#"<rect class="floor-rect" x="{}" y="{}" width="{}" height="{}" fill="{}"><title>{}</title></rect>"#,
            rect.min[0],
            rect.min[1],
            rect.max[0] - rect.min[0],
            rect.max[1] - rect.min[1],
            grey(rect.grey),
            escape(&rect.name),
        );
    }
    for (i, t) in scenario.targets.iter().enumerate() {
        let occupied = metrics.targets_occupied.get(i).copied().unwrap_or(false);
        let _ = writeln!(
            s,
            r#"<circle class="target" cx="{}" cy="{}" r="{}" fill="{}" stroke="{}" stroke-width="0.03"><title>target {i}</title></circle>"#,
            t.centre[0],
            t.centre[1],
            t.radius,
            grey(t.grey),
            if occupied { "#e31a1c" } else { "#999999" },
        );
    }
    let n = &scenario.nest;
    let _ = writeln!(
        s,
        r##"<rect class="nest" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#555555" stroke-width="0.02" stroke-dasharray="0.1 0.06"/>"##,
        n.min[0],
        n.min[1],
        n.max[0] - n.min[0],
        n.max[1] - n.min[1],
    );
    let _ = writeln!(
        s,
        r##"<circle class="nest-opening" cx="{}" cy="{}" r="0.05" fill="none" stroke="#555555" stroke-width="0.02"/>"##,
        n.opening[0], n.opening[1],
    );
    for o in &arena.boxes {
        let half = o.half_extents();
        let _ = writeln!(
            s,
            r##"<rect class="box" x="{:.6}" y="{:.6}" width="{:.6}" height="{:.6}" transform="translate({:.6} {:.6}) rotate({:.6})" fill="#5a4a3a" fill-opacity="{}"><title>{} (height {} m)</title></rect>"##,
            -half[0],
            -half[1],
            o.size[0],
            o.size[1],
            o.centre[0],
            o.centre[1],
            o.yaw_deg,
            // Boxes lower than the RAB emitters are drawn faint: messages pass over them.
            if scenario
                .devices
                .range_and_bearing
                .as_ref()
                .is_none_or(|rab| o.height >= rab.height)
            {
                1.0
            } else {
                0.4
            },
            escape(&o.name),
            o.height,
        );
    }
    // Chain links under the robots.
    let by_id = |id: u32| bodies.iter().find(|b| b.id == id);
    for (a, b) in chain_links(scenario, arena, bodies, states) {
        if let (Some(a), Some(b)) = (by_id(a), by_id(b)) {
            let _ = writeln!(
                s,
                r##"<line class="link" x1="{:.4}" y1="{:.4}" x2="{:.4}" y2="{:.4}" stroke="#33a02c" stroke-width="0.025" stroke-opacity="0.7"/>"##,
                a.pose.x, a.pose.y, b.pose.x, b.pose.y,
            );
        }
    }
    for (i, b) in bodies.iter().enumerate() {
        if b.liveness == Liveness::Removed {
            continue;
        }
        let code = states.get(i).copied().unwrap_or(u8::MAX);
        let chain = in_chain.get(i).copied().unwrap_or(false);
        let failed = !b.is_alive();
        let p = b.pose;
        let (sn, cs) = p.yaw.sin_cos();
        let (fill, class) = if failed {
            (FAILED_FILL, "robot failed".to_string())
        } else {
            (state_colour(code), format!("robot state-{code}"))
        };
        let _ = writeln!(
            s,
            r##"<circle class="{class}" cx="{:.4}" cy="{:.4}" r="{r:.6}" fill="{fill}" stroke="#000000" stroke-width="{}"><title>robot {} ({}{}{})</title></circle>"##,
            p.x,
            p.y,
            if chain { 0.014 } else { 0.005 },
            b.id,
            state_code::name(code),
            if chain { ", in chain" } else { "" },
            if failed { ", failed" } else { "" },
        );
        let _ = writeln!(
            s,
            r##"<line class="heading" x1="{:.4}" y1="{:.4}" x2="{:.4}" y2="{:.4}" stroke="#000000" stroke-width="0.012"/>"##,
            p.x,
            p.y,
            p.x + (r + g) * cs,
            p.y + (r + g) * sn,
        );
        if failed {
            let d = r * std::f64::consts::FRAC_1_SQRT_2;
            let _ = writeln!(
                s,
                r##"<path class="failed-mark" d="M {:.4} {:.4} L {:.4} {:.4} M {:.4} {:.4} L {:.4} {:.4}" stroke="#000000" stroke-width="0.015"/>"##,
                p.x - d,
                p.y - d,
                p.x + d,
                p.y + d,
                p.x - d,
                p.y + d,
                p.x + d,
                p.y - d,
            );
        }
    }
    s.push_str("</g>\n");

    // Legend and numbers, in pixels.
    let lx = width + 10.0;
    let mut y = MARGIN + 12.0;
    let line = |s: &mut String, text: &str, y: &mut f64| {
        let _ = writeln!(
            s,
            r#"<text x="{lx:.0}" y="{:.0}">{}</text>"#,
            *y,
            escape(text)
        );
        *y += 17.0;
    };
    let occupied = metrics.targets_occupied.iter().filter(|&&o| o).count();
    let alive = bodies.iter().filter(|b| b.is_alive()).count();
    for text in [
        format!("{}, tick {tick}", scenario.name),
        format!("robots alive {alive} of {}", bodies.len()),
        format!("targets occupied {occupied} of {}", scenario.targets.len()),
        format!("robots in chain {}", metrics.robots_in_chain),
        format!("first target {}", tick_or_dash(metrics.first_target_tick)),
        format!("completion {}", tick_or_dash(metrics.completion_tick)),
        format!(
            "connected completion {}",
            tick_or_dash(metrics.connected_completion_tick)
        ),
    ] {
        line(&mut s, &text, &mut y);
    }
    y += 10.0;
    let codes = [
        state_code::EXIT_NEST,
        state_code::SPOT_REACHED,
        state_code::CHAIN_END,
        state_code::CHAIN_MEMBER,
        state_code::CHAIN_JUNCTION,
        state_code::CHAIN_FOLLOWING,
        state_code::ATTACHING,
        state_code::EXPLORER,
    ];
    let swatch = |s: &mut String, fill: &str, label: &str, y: &mut f64| {
        let _ = writeln!(
            s,
            r##"<circle class="legend" cx="{:.0}" cy="{:.0}" r="6" fill="{fill}" stroke="#000000"/><text x="{:.0}" y="{:.0}">{}</text>"##,
            lx + 6.0,
            *y - 4.0,
            lx + 18.0,
            *y,
            escape(label),
        );
        *y += 17.0;
    };
    for code in codes {
        swatch(&mut s, state_colour(code), state_code::name(code), &mut y);
    }
    swatch(&mut s, FAILED_FILL, "failed (crossed)", &mut y);
    line(&mut s, "thick rim: in chain", &mut y);
    line(&mut s, "green lines: chain robots that", &mut y);
    line(&mut s, "hear each other", &mut y);
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::Pose;
    use crate::sim::scenario::DEFAULT_SCENARIO_TOML;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "test", &[]).unwrap()
    }

    /// Every tag closed in order: enough XML to catch a broken template.
    fn assert_well_formed(svg: &str) {
        let mut stack: Vec<&str> = Vec::new();
        let mut rest = svg;
        while let Some(open) = rest.find('<') {
            let text = &rest[..open];
            assert!(!text.contains('>'), "stray > in {text:?}");
            let close = rest[open..].find('>').expect("unclosed tag") + open;
            let tag = &rest[open + 1..close];
            assert!(!tag.contains('<'), "< inside a tag: {tag:?}");
            assert_eq!(tag.matches('"').count() % 2, 0, "odd quotes in {tag:?}");
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop(), Some(name), "mismatched </{name}>");
            } else if !tag.ends_with('/') {
                stack.push(tag.split_whitespace().next().unwrap());
            }
            rest = &rest[close + 1..];
        }
        assert!(stack.is_empty(), "unclosed: {stack:?}");
        for (i, _) in svg.match_indices('&') {
            let entity = &svg[i..svg[i..].find(';').map_or(svg.len(), |k| i + k + 1)];
            assert!(
                ["&amp;", "&lt;", "&gt;", "&quot;"].contains(&entity),
                "bad entity {entity:?}"
            );
        }
    }

    #[test]
    fn one_robot_shape_per_robot_and_well_formed() {
        let mut s = scenario();
        s.name = "a <tricky> & \"quoted\" name".into();
        let arena = crate::sim::motion::test_arena(&s);
        let mut bodies: Vec<Body> = (0..12)
            .map(|i| Body {
                id: i + 1,
                pose: Pose {
                    x: -1.5 + 0.25 * i as f64,
                    y: -3.0,
                    yaw: 0.3 * i as f64,
                },
                liveness: Liveness::Alive,
                failed_at: None,
            })
            .collect();
        bodies[3].liveness = Liveness::FailedInert;
        bodies[4].liveness = Liveness::Removed;
        let states = [0, 1, 2, 3, 4, 5, 6, 7, 2, 3, 3, 99];
        let in_chain = [
            false, true, true, true, true, false, false, false, true, true, true, false,
        ];
        let metrics = Metrics {
            targets_occupied: vec![true, false, false, false, false],
            first_target_tick: Some(12),
            ..Metrics::default()
        };
        let svg = render_parts(&s, &arena, &bodies, &states, &in_chain, 42, &metrics);
        assert_well_formed(&svg);
        assert!(svg.starts_with("<svg ") && svg.ends_with("</svg>\n"));
        // One circle per robot still in the arena; the removed one is gone.
        assert_eq!(svg.matches(r#"<circle class="robot"#).count(), 11);
        assert_eq!(svg.matches(r#"class="robot failed""#).count(), 1);
        assert_eq!(svg.matches(r#"class="failed-mark""#).count(), 1);
        assert_eq!(svg.matches(r#"class="heading""#).count(), 11);
        assert_eq!(svg.matches(r#"class="box""#).count(), s.arena.boxes.len());
        assert_eq!(svg.matches(r#"class="target""#).count(), 5);
        assert!(svg.contains("tick 42"));
        assert!(svg.contains("first target 12"));
        // Robots 9, 10 and 11 (chain end, member, member) 0.25 m apart hear each other;
        // robot 3 (chain end) hears 2 (spot reached) but 4 (member) is failed.
        assert!(svg.matches(r#"class="link""#).count() >= 3);
        // North is up: the nest (south) is drawn below the room (north).
        let nest_y: f64 = attr(&svg, r#"class="nest""#, "y");
        assert_eq!(nest_y, -5.0, "world coordinates inside the flipped group");
        assert!(svg.contains("matrix(80 0 0 -80 "));
    }

    #[test]
    fn render_draws_a_placed_world() {
        let s = scenario();
        let mut world = World::new(&s, 4).unwrap();
        world.fail(7, crate::FailureMode::Inert).unwrap();
        world.fail(9, crate::FailureMode::Remove).unwrap();
        let svg = render(&world);
        assert_well_formed(&svg);
        assert_eq!(svg.matches(r#"<circle class="robot"#).count(), 49);
        assert_eq!(svg.matches(r#"class="robot failed""#).count(), 1);
        assert!(svg.contains("robots alive 48 of 50"));
    }

    fn attr(svg: &str, marker: &str, name: &str) -> f64 {
        let at = svg.find(marker).unwrap();
        let rest = &svg[at..];
        let key = format!(" {name}=\"");
        let start = rest.find(&key).unwrap() + key.len();
        let end = start + rest[start..].find('"').unwrap();
        rest[start..end].parse().unwrap()
    }
}
