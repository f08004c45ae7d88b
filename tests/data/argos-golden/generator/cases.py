"""The hand-placed golden cases: what generate.py runs in ARGoS, family by family.

Every family becomes one JSON file in tests/data/argos-golden/. A case names its arena, floor,
entities, robots and each robot's controller (sensors, actuators, the plan of actions its
dump.lua performs and the ticks it dumps); generate.py turns it into an .argos file through
experiment.argos.in. Poses are in metres and degrees as the XML takes them.
"""

import math
import re

# The foot-bot's body radius, 0.085036758f widened to double (ARGoS writes it as a float
# literal); placements that must touch exactly use this value.
R = 0.0850367546081543
SEED = 16071
TPS = 10

# ---------------------------------------------------------------- entity builders


def robot(rid, x, y, yaw=0, controller=None, **attributes):
    return {"id": rid, "position": [x, y, 0], "yaw_deg": yaw,
            "attributes": {k: v for k, v in attributes.items()},
            "controller": controller or "ctrl_" + rid}


def box(bid, size, position, yaw=0, movable=False, mass=None):
    b = {"id": bid, "size": list(size), "position": list(position), "orientation_deg": [yaw, 0, 0],
         "movable": movable}
    if movable:
        b["mass"] = mass
    return b


def cylinder(cid, radius, height, position, movable=False, mass=None):
    c = {"id": cid, "radius": radius, "height": height, "position": list(position),
         "orientation_deg": [0, 0, 0], "movable": movable}
    if movable:
        c["mass"] = mass
    return c


COLOURS = {
    "black": (0, 0, 0), "white": (255, 255, 255), "red": (255, 0, 0), "green": (0, 255, 0),
    "blue": (0, 0, 255), "magenta": (255, 0, 255), "cyan": (0, 255, 255), "yellow": (255, 255, 0),
    "orange": (255, 140, 0), "brown": (165, 42, 42), "purple": (160, 32, 240),
    "gray10": (26, 26, 26), "gray20": (51, 51, 51), "gray30": (77, 77, 77),
    "gray40": (102, 102, 102), "gray50": (127, 127, 127), "gray60": (153, 153, 153),
    "gray70": (179, 179, 179), "gray80": (204, 204, 204), "gray90": (229, 229, 229),
}


def light(lid, position, color="yellow", intensity=1.0, medium="leds"):
    return {"id": lid, "position": list(position), "color": color,
            "color_rgb": list(COLOURS[color]), "intensity": intensity, "medium": medium}


def experiment_length(ticks, tps=TPS):
    """The `length` (seconds) for which ARGoS runs exactly `ticks` steps: it stops once
    its clock reaches static_cast<UInt32>(length * ticks_per_second)."""
    length = ticks / tps
    while int(length * tps) < ticks:
        length = math.nextafter(length, math.inf)
    return length


def case(name, description, robots, sensors, actuators, devices, dump, ticks,
         plans=None, plan=None, checks=None, boxes=(), cylinders=(), lights=(),
         arena=None, floor=None, media=None, seed=SEED, loop_functions=None,
         sensor_overrides=None, shared_controller=None, noise=None, expect_failure=False):
    """One case. `plan` is the plan of every robot, `plans` maps robot ids to their own;
    `sensor_overrides` maps robot ids to a sensor list replacing `sensors`."""
    plans = plans or {}
    sensor_overrides = sensor_overrides or {}
    if shared_controller is None and not plans and not sensor_overrides:
        shared_controller = "ctrl"
    controllers = {}
    for r in robots:
        if shared_controller:
            r["controller"] = shared_controller
        cid = r["controller"]
        if cid in controllers:
            continue
        controllers[cid] = {
            "sensors": [dict(s) for s in sensor_overrides.get(r["id"], sensors)],
            "actuators": [dict(a) for a in actuators],
            "plan": [list(p) for p in plans.get(r["id"], plan or [])],
            "dump": dump,
            "devices": list(devices),
        }
    return {
        "name": name,
        "description": description,
        "checks": checks or description,
        "arena": arena or {"size": [4, 4, 1], "center": [0, 0, 0.5]},
        "floor": floor,
        "boxes": list(boxes),
        "cylinders": list(cylinders),
        "lights": list(lights),
        "robots": robots,
        "controllers": controllers,
        "media": media or [{"element": "range_and_bearing", "id": "rab"},
                           {"element": "led", "id": "leds"}],
        "framework": {"ticks_per_second": TPS, "random_seed": seed, "threads": 0,
                      "length": experiment_length(ticks)},
        "loop_functions": loop_functions,
        "noise": noise,
        "expect_failure": expect_failure,
    }


# ---------------------------------------------------------------- the study's four files

LEGACY_SENSORS = [
    {"element": "footbot_base_ground", "implementation": "rot_z_only"},
    {"element": "footbot_distance_scanner", "implementation": "rot_z_only", "show_rays": "false"},
    {"element": "footbot_motor_ground", "implementation": "rot_z_only"},
    {"element": "footbot_proximity", "implementation": "default", "show_rays": "false"},
    {"element": "range_and_bearing", "implementation": "medium", "medium": "rab", "show_rays": "false"},
    {"element": "positioning", "implementation": "default"},
]
LEGACY_ACTUATORS = [
    {"element": "differential_steering", "implementation": "default"},
    {"element": "footbot_distance_scanner", "implementation": "default"},
    {"element": "leds", "implementation": "default", "medium": "leds"},
    {"element": "range_and_bearing", "implementation": "default"},
]
LEGACY_ARENA_BOXES = [
    ("wall_perimeter_north", (8.0, 0.1, 1.0), (0.0, 5.0, 0.0), 0.0),
    ("wall_perimeter_south", (8.0, 0.1, 1.0), (0.0, -5.0, 0.0), 0.0),
    ("wall_perimeter_west", (0.1, 10.0, 1.0), (4.0, 0.0, 0.0), 0.0),
    ("wall_perimeter_east", (0.1, 10.0, 1.0), (-4.0, 0.0, 0.0), 0.0),
    ("wall_deployment_east", (0.1, 4.0, 1.0), (2.0, -3.0, 0.0), 0.0),
    ("wall_deployment_west", (0.1, 4.0, 1.0), (-2.0, -3.0, 0.0), 0.0),
    ("wall_deployment_north_east", (1.25, 0.1, 1.0), (1.375, -1.0, 0.0), 0.0),
    ("wall_deployment_north_west", (1.25, 0.1, 1.0), (-1.375, -1.0, 0.0), 0.0),
    ("wall_room_east", (0.1, 4.0, 1.0), (2.0, 3.0, 0.0), 0.0),
    ("wall_room_west", (0.1, 4.0, 1.0), (-2.0, 3.0, 0.0), 0.0),
    ("wall_room_north_east", (1.25, 0.1, 1.0), (1.375, 1.0, 0.0), 0.0),
    ("wall_room_north_west", (1.25, 0.1, 1.0), (-1.375, 1.0, 0.0), 0.0),
    ("obstacle_north", (1.5, 1.5, 1.0), (0.0, 3.0, 0.0), 60.0),
    ("obstacle_north_west", (1.0, 1.5, 1.0), (-3.5, 2.5, 0.0), 0.0),
    ("obstacle_south_west", (1.0, 1.0, 1.0), (-3.5, -3.5, 0.0), 0.0),
    ("obstacle_east", (1.0, 2.0, 1.0), (3.5, 1.0, 0.0), 0.0),
    ("obstacle_south_east", (0.75, 1.0, 1.0), (2.375, -3.0, 0.0), 0.0),
]

LEGACY_UNITS = {
    "robot pose": "x,y in m (arena frame), yaw_deg in degrees CCW from +x (XML orientation=\"yaw,0,0\")",
    "proximity.value": "dimensionless 0..1 (foot-bot model: 1 if d<0.009889556 m else 0.0100527/(d+0.000163144), clamped; 0 if no hit within 0.1 m)",
    "proximity.angle": "rad, robot frame, CCW positive, signed (-pi,pi]",
    "motor_ground.value": "0..1 grey level (WHITE=1, BLACK=0, GRAY90=229.00001525878906/255 because ToGrayScale uses float32)",
    "motor_ground.offset": "[x,y] in cm, robot frame (x forward, y left)",
    "base_ground.value": "0/1 (black/white thresholded at 0.5); extra sensor present in the original XML",
    "scanner.angle": "rad, robot frame, CCW positive, signed; each list sorted by ascending angle (std::map key)",
    "scanner.distance": "cm from the ray start (which is on the body circle, R from centre); -1 = hit closer than min distance (long range 12 cm), -2 = no hit",
    "rab.range": "cm, centre-to-centre (both RAB emitters at z=0.1)",
    "rab.horizontal_bearing": "rad, robot frame, CCW positive, in [-pi,pi]",
    "rab.vertical_bearing": "rad (elevation), always 0 here",
    "rab.data": "10 bytes as numbers",
    "tick": "controller step counter = ARGoS simulation clock (1 = first step)",
}

RPM = {"mode": "rpm", "value": 6.283185307179586,
       "call_in_init": "robot.distance_scanner.enable(); robot.distance_scanner.set_rpm(v)"}


def lock(v):
    return {"mode": "angle", "value": v,
            "call_in_init": "robot.distance_scanner.enable(); robot.distance_scanner.set_angle(v)"}


def legacy_case(name, description, robots, scanner=RPM, extra_boxes=(), derived=None, ticks=3):
    """A case of the landmarks arena in the layout of the study's four files."""
    rs = [robot(rid, x, y, yaw) for rid, x, y, yaw in robots]
    boxes = [box(i, s, p, y) for i, s, p, y in LEGACY_ARENA_BOXES]
    boxes += [box(b["id"], (b["sx"], b["sy"], b["sz"]), (b["x"], b["y"], 0)) for b in extra_boxes]
    verb = "scan_rpm" if scanner["mode"] == "rpm" else "scan_angle"
    c = case(name, description, rs, LEGACY_SENSORS, LEGACY_ACTUATORS,
             ["pose", "proximity", "motor_ground", "base_ground", "scanner", "rab"],
             "1-%d" % ticks, ticks,
             plan=[("init", "scan", "on"), ("init", verb, scanner["value"]), (1, "rab_id", 1)],
             boxes=boxes,
             arena={"size": [8, 10, 1], "center": [0, 0, 0],
                    "attributes": {"positional_index": "grid", "positional_grid_size": "25,25,1"}},
             floor={"source": "loop_functions", "pixels_per_meter": 100},
             media=[{"element": "range_and_bearing", "id": "rab", "index": "grid", "grid_size": "3,3,1"},
                    {"element": "led", "id": "leds", "index": "grid", "grid_size": "3,3,1"}],
             loop_functions={"floor": "landmarks"},
             shared_controller="controller")
    for r in rs:
        r["attributes"]["rab_range"] = 1.5
    c["legacy"] = {
        "name": name, "description": description, "scanner": scanner,
        "robots": [{"id": rid, "x": x, "y": y, "yaw_deg": yaw} for rid, x, y, yaw in robots],
        "extra_boxes": list(extra_boxes), "derived": derived or {},
    }
    return c


def legacy_reading(rid, r):
    """A dump.lua record in the layout of the study's four files."""
    p = r["pose"]
    return {
        "pose_echo": {"x": p["position"][0], "y": p["position"][1], "z": p["position"][2],
                      "yaw_deg": math.degrees(2 * math.atan2(p["orientation"][3], p["orientation"][0])),
                      "quat_wxyz": p["orientation"]},
        "proximity": r["proximity"],
        "motor_ground": r["motor_ground"],
        "base_ground": r["base_ground"],
        "scanner_short": r["scanner"]["short_range"],
        "scanner_long": r["scanner"]["long_range"],
        "rab": r["rab"],
        "numeric_id": int(re.search(r"\d+", rid).group(0)),
    }


def legacy_header(configuration, description):
    return {
        "argos_version": "3.0.0-beta59-78-g421bd763 (git describe)",
        "argos_commit": "421bd7630f895098b2ec60408edbb86991ff04b5",
        "argos_commit_date": "2025-03-10",
        "argos_repo": "https://github.com/ilpincy/argos3",
        "build": "Release (-O3), ARGOS_USE_DOUBLE=ON (Real=double), Lua 5.3, no Qt",
        "physics_engine": "dynamics2d (id dyn2d)",
        "ticks_per_second": 10,
        "threads": 0,
        "random_seed": 16071,
        "loop_functions": "landmarks (floor: nest rect x[-2,2] y[-5,-1] GRAY90 inclusive bounds; target discs r=0.3 (strict <) at (-3.5,-4.5),(-3.5,4),(1,4.5),(3.5,3),(3,-4.5) BLACK; else WHITE)",
        "controller_sensors": [
            "footbot_proximity default",
            "footbot_motor_ground rot_z_only",
            "footbot_base_ground rot_z_only",
            "footbot_distance_scanner rot_z_only",
            "range_and_bearing medium (medium rab, grid index 3,3,1, check_occlusions default=true)",
            "positioning default (extra, only to echo the ground-truth pose)",
        ],
        "controller_actuators": [
            "differential_steering default",
            "footbot_distance_scanner default",
            "leds default (medium leds)",
            "range_and_bearing default",
        ],
        "foot_bot": "rab_range=1.5 m, rab_data_size=10 (default), body radius 0.085036758f = 0.0850367546081543 m as double (used for all placements below, R)",
        "units": LEGACY_UNITS,
        "configuration": configuration,
        "description": description,
        "arena_boxes": [{"id": i, "size": list(s), "position": list(p), "yaw_deg": y}
                        for i, s, p, y in LEGACY_ARENA_BOXES],
    }


def wall_gap(gap):
    return legacy_case(
        "prox_wall_gap_%s" % gap,
        "one robot heading 0 (facing +x) with body surface %s m from the inner face x=3.95 of the +x perimeter wall (box wall_perimeter_west)" % gap,
        [("fb1", 3.95 - gap - R, -1.5, 0)],
        derived={"surface_gap_m": gap, "centre_to_face_m": R + gap})


def legacy_families():
    d2 = 2 * R + 0.03
    prox = [wall_gap(g) for g in (0.005, 0.02, 0.05, 0.09, 0.12)] + [
        legacy_case("prox_corner_front_yaw45",
                    "robot yaw 45 deg on the diagonal SW of the SW corner (3,0) of obstacle_east, facing it; body surface 0.04 m from the corner",
                    [("fb1", 3.0 - (R + 0.04) / math.sqrt(2), -((R + 0.04) * math.sqrt(0.5)), 45)],
                    derived={"corner": [3.0, 0.0], "surface_to_corner_m": 0.04}),
        legacy_case("prox_corner_back_yaw45",
                    "robot yaw 45 deg at (-2.9,-2.88), just NE of the NE corner (-3,-3) of obstacle_south_west (corner behind it, slightly off-axis)",
                    [("fb1", -2.9, -2.88, 45)],
                    derived={"corner": [-3.0, -3.0], "centre_to_corner_m": math.hypot(0.1, 0.12),
                             "surface_to_corner_m": math.hypot(0.1, 0.12) - R}),
        legacy_case("prox_side_by_side_gap_0.03",
                    "two robots heading 0, side by side along y (fb2 to the +y/left of fb1), body surfaces 0.03 m apart (centres 2R+0.03)",
                    [("fb1", 0.0, 0.0, 0), ("fb2", 0.0, d2, 0)],
                    derived={"surface_gap_m": 0.03, "centre_distance_m": d2}),
        legacy_case("prox_face_to_face_gap_0.03",
                    "two robots face to face on y=0: fb1 at origin heading 0, fb2 at (2R+0.03,0) heading 180; body surfaces 0.03 m apart (each front carries the dynamics2d gripper disc r=0.01 at (R,0), so nose-to-nose gap is 0.01)",
                    [("fb1", 0.0, 0.0, 0), ("fb2", d2, 0.0, 180)],
                    derived={"surface_gap_m": 0.03, "gripper_tip_gap_m": 0.01}),
        legacy_case("prox_nose_to_tail_gap_0.03",
                    "two robots in file on y=0, both heading 0: fb1 at origin, fb2 at (2R+0.03,0); fb1 looks at fb2's back, fb2's rear sensors see fb1's gripper disc (gap 0.02)",
                    [("fb1", 0.0, 0.0, 0), ("fb2", d2, 0.0, 0)],
                    derived={"surface_gap_m": 0.03, "fb1_gripper_tip_to_fb2_body_m": 0.02}),
        legacy_case("prox_gripper_hit",
                    "fb1 at origin heading 0; fb2 at (2R+0.03,0) heading 7.5 deg, so fb2 sensor 12 (local 172.5 deg) points exactly along -x at y=0 onto fb1's gripper disc (r=0.01f at (R,0)); ray-start to gripper distance 0.02",
                    [("fb1", 0.0, 0.0, 0), ("fb2", d2, 0.0, 7.5)],
                    derived={"surface_gap_m": 0.03, "fb2_sensor12_to_fb1_gripper_m": 0.02}),
    ]
    ground = [
        legacy_case("ground_in_nest", "robot fully inside the nest (GRAY90) at (0,-3), heading 0",
                    [("fb1", 0.0, -3.0, 0)]),
        legacy_case("ground_on_target_centre", "robot centred on target (-3.5,-4.5), heading 0",
                    [("fb1", -3.5, -4.5, 0)]),
        legacy_case("ground_target_offset_0.25_yaw0",
                    "robot centre 0.25 m east of target centre (1,4.5), heading 0 (front sensors outside the disc)",
                    [("fb1", 1.25, 4.5, 0)]),
        legacy_case("ground_target_offset_0.25_yaw90",
                    "robot centre 0.25 m east of target centre (1,4.5), heading 90",
                    [("fb1", 1.25, 4.5, 90)]),
        legacy_case("ground_nest_north_edge_yaw0",
                    "robot centred on the nest north boundary y=-1 in the opening (x=0), heading 0",
                    [("fb1", 0.0, -1.0, 0)]),
        legacy_case("ground_nest_north_edge_yaw90",
                    "robot centred on the nest north boundary y=-1 in the opening (x=0), heading 90",
                    [("fb1", 0.0, -1.0, 90)]),
    ]
    rab = [
        legacy_case("rab_pair_%.2f" % d,
                    "pair in the y=0 corridor, centre distance %s m; fb1 at (-0.75,0) heading 0, fb2 to its east heading 90" % (
                        "1" if d == 1.0 else repr(d)),
                    [("fb1", -0.75, 0.0, 0), ("fb2", x2, 0.0, 90)],
                    derived={"centre_distance_m": d})
        for d, x2 in ((1.0, 0.25), (1.49, 0.74), (1.5, 0.75), (1.51, 0.76))
    ] + [
        legacy_case("rab_line3_0.5",
                    "three robots in a straight line along y=0, 0.5 m apart, all heading 0 (does fb2 occlude fb1<->fb3?)",
                    [("fb1", -0.5, 0.0, 0), ("fb2", 0.0, 0.0, 0), ("fb3", 0.5, 0.0, 0)]),
        legacy_case("rab_tall_box_between",
                    "robots 1.2 m apart at (-0.6,0),(0.6,0) with an added box golden_box 0.2x0.2x0.5 (height 0.5 m) at (0,0) between them",
                    [("fb1", -0.6, 0.0, 0), ("fb2", 0.6, 0.0, 0)],
                    extra_boxes=[{"id": "golden_box", "sx": 0.2, "sy": 0.2, "sz": 0.5, "x": 0, "y": 0}]),
        legacy_case("rab_low_box_between",
                    "robots 1.2 m apart at (-0.6,0),(0.6,0) with an added LOW box golden_lowbox 0.2x0.2x0.05 (height 0.05 m, below the 0.1 m RAB elevation) at (0,0)",
                    [("fb1", -0.6, 0.0, 0), ("fb2", 0.6, 0.0, 0)],
                    extra_boxes=[{"id": "golden_lowbox", "sx": 0.2, "sy": 0.2, "sz": 0.05, "x": 0, "y": 0}]),
        legacy_case("rab_wall_between",
                    "robots 1.2 m apart at (1.375,0.4),(1.375,1.6) with the arena wall wall_room_north_east (y in [0.95,1.05], x in [0.75,2]) between them",
                    [("fb1", 1.375, 0.4, 0), ("fb2", 1.375, 1.6, 0)]),
        legacy_case("rab_bearing", "bearing check: fb1 at origin heading 90, fb2 1 m to its east at (1,0) heading 0",
                    [("fb1", 0.0, 0.0, 90), ("fb2", 1.0, 0.0, 0)]),
        legacy_case("rab_list_order",
                    "list-order check: three robots declared in XML order fb3, fb1, fb2 (triangle, all mutually in range, no occlusion)",
                    [("fb3", 0.0, 0.3, 0), ("fb1", -0.3, -0.2, 0), ("fb2", 0.3, -0.2, 0)]),
    ]
    wall = "robot at (3.45,-1.5) heading 0, centre 0.5 m from the +x wall face x=3.95; scanner locked set_angle(%s)"
    trio = [("fb1", 0.0, 0.0, 0), ("fb2", 0.2, 0.0, 0), ("fb3", 0.0, 1.0, 0)]
    robots3 = "fb1 at origin heading 0; fb2 centre 0.2 m in front (+x), fb3 centre 1.0 m to the left (+y); scanner locked set_angle(%s)"
    scanner = [
        legacy_case("scan_wall_lock_0", wall % "0", [("fb1", 3.45, -1.5, 0)], scanner=lock(0.0)),
        legacy_case("scan_wall_lock_pi_over_4", wall % "pi_over_4", [("fb1", 3.45, -1.5, 0)],
                    scanner=lock(math.pi / 4)),
        legacy_case("scan_wall_lock_pi_over_2", wall % "pi_over_2", [("fb1", 3.45, -1.5, 0)],
                    scanner=lock(math.pi / 2)),
        legacy_case("scan_wall_yaw30_lock_pi_over_2",
                    "robot at (3.45,-1.5) heading 30 deg; scanner locked set_angle(pi/2)",
                    [("fb1", 3.45, -1.5, 30)], scanner=lock(math.pi / 2)),
        legacy_case("scan_wall_rotating",
                    "robot at (3.45,-1.5) heading 0; scanner rotating set_rpm(2*pi) as in the original controller",
                    [("fb1", 3.45, -1.5, 0)], ticks=5),
        legacy_case("scan_robots_lock_0", robots3 % "0", trio, scanner=lock(0.0)),
        legacy_case("scan_robots_lock_pi_over_2", robots3 % "pi_over_2", trio, scanner=lock(math.pi / 2)),
        legacy_case("scan_robots_rotating", "same three robots; scanner rotating set_rpm(2*pi)", trio, ticks=5),
    ]
    return [
        {"name": "proximity", "file": "proximity.json", "cases": prox,
         "header": legacy_header("proximity", "Proximity sensor (footbot_proximity default): robot vs wall at several gaps, 45 deg near box corners, two robots side by side")},
        {"name": "ground", "file": "ground.json", "cases": ground,
         "header": legacy_header("ground", "Motor ground sensor (footbot_motor_ground rot_z_only) over nest / target / white floor")},
        {"name": "rab", "file": "rab.json", "cases": rab,
         "header": legacy_header("rab", "Range-and-bearing (medium rab, rab_range 1.5 m): range threshold, occlusion, bearing convention, list order")},
        {"name": "scanner", "file": "scanner.json", "cases": scanner,
         "header": legacy_header("scanner", "Distance scanner (footbot_distance_scanner rot_z_only): locked angles and rotating mode")},
    ]


# ---------------------------------------------------------------- ground over image floors

POSITIONING = {"element": "positioning", "implementation": "default"}
STEERING = {"element": "differential_steering", "implementation": "default"}
GROUND_SENSORS = [
    {"element": "footbot_motor_ground", "implementation": "rot_z_only"},
    {"element": "footbot_base_ground", "implementation": "rot_z_only"},
    POSITIONING,
]
GROUND_DEVICES = ["pose", "motor_ground", "base_ground"]


def image(name, w, h):
    return {"source": "image", "path": "generator/floors/" + name, "size_px": [w, h]}


PATTERN = image("pattern_8x8.png", 8, 8)


def family_case(sensors, actuators, devices, default_ticks=None):
    """The case builder of a family whose robots all carry `sensors` and `actuators`, dump
    `devices` from tick 0 (inside init()) on, and follow their own plans."""
    def make(name, description, robots, plans, ticks=default_ticks, **kw):
        return case(name, description, robots, sensors, actuators, devices, "0-%d" % ticks, ticks,
                    plans=plans, **kw)
    return make


def ground_case(name, description, robots, floor=PATTERN, arena=None, ticks=2, **kw):
    return case(name, description, robots, GROUND_SENSORS, [STEERING], GROUND_DEVICES,
                "0-%d" % ticks, ticks, floor=floor, arena=arena, **kw)


def ground_family():
    cases = []
    # One robot at the centre of every pixel of the 8x8 pattern (0.5 m pixels over 4x4 m).
    rs = []
    for row in range(8):
        for col in range(8):
            rs.append(robot("fb%d" % (len(rs) + 1), -2 + 0.5 * col + 0.25, 2 - 0.5 * row - 0.25, 0))
    cases.append(ground_case(
        "ground_pattern_pixel_centres",
        "64 robots, heading 0, one at the centre of each pixel of pattern_8x8.png (fb1 at the image's "
        "top-left pixel, row by row); every sensor lies inside its robot's pixel",
        rs))
    # Robots centred on pixel boundaries and corners, several headings.
    spots = [(-1.5, 1.75, 0), (-1.0, 1.75, 90), (-0.5, 1.75, 45), (0.5, 1.25, 180), (1.0, 0.75, -90),
             (-1.75, 1.0, 0), (-1.25, 0.5, 90), (0.25, 0.5, 30), (1.75, -0.5, 135),
             (-1.5, 1.5, 45), (0.0, 1.5, 0), (-1.0, 1.0, 30), (1.0, 1.5, 135), (1.5, 1.0, -60),
             (-1.0, -1.0, 180), (0.0, -1.0, -90), (-1.5, -1.5, 225), (1.0, -1.5, 10), (0.5, 0.0, -170),
             (0.0, 0.0, 90)]
    cases.append(ground_case(
        "ground_pattern_pixel_edges",
        "robots centred on pixel boundaries (x or y a multiple of 0.5) and on pixel corners, at "
        "headings 0..225: the four motor sensors and eight base sensors fall in different pixels",
        [robot("fb%d" % (i + 1), x, y, yaw) for i, (x, y, yaw) in enumerate(spots)]))
    # A sensor exactly on a pixel boundary, as far as double arithmetic allows.
    cases.append(ground_case(
        "ground_pattern_sensor_on_boundary",
        "sensors placed on pixel boundaries: fb1's front motor sensors at x = -1.5 (x = -1.5 - 0.063), "
        "fb2's base sensor 1 (offset (8,0) cm) at x = -0.5, fb3's base sensor 3 (offset (0,8) cm) at "
        "y = 0.5, fb4 heading 90 with its front motor sensors at y = 1.0; a sensor on a boundary reads "
        "the pixel on its +x / +y side",
        [robot("fb1", -1.5 - 0.063, 1.25, 0), robot("fb2", -0.5 - 0.08, 0.25, 0),
         robot("fb3", 0.75, 0.5 - 0.08, 0), robot("fb4", 1.25, 1.0 - 0.063, 90)]))
    # The arena's edges (no walls, the floor image covers exactly the arena).
    cases.append(ground_case(
        "ground_pattern_arena_edges_inside",
        "robots close to the four edges and corners of the arena (and of the image), every sensor "
        "still inside: 0.1 m from the edges, headings toward and away from the edge",
        [robot("fb1", 1.9, 0.0, 0), robot("fb2", -1.9, 0.0, 180), robot("fb3", 0.25, 1.9, 90),
         robot("fb4", 0.25, -1.9, -90), robot("fb5", 1.9, 1.9, 45), robot("fb6", -1.9, -1.9, 45),
         robot("fb7", -1.9, 1.9, 0), robot("fb8", 1.9, -1.9, 180)]))
    cases.append(ground_case(
        "ground_pattern_beyond_minus_edges",
        "fb1 at x = -1.95 heading 0 (its rear sensors at x = -2.013, outside the arena and the image), "
        "fb2 at y = -1.95 heading 90 (rear sensors at y = -2.013), fb3 at (-1.95,-1.95) heading 45: "
        "the pixel index (x + 2) * 2 lies in (-1, 0) and truncates to 0, so these sensors read the "
        "image's edge pixels",
        [robot("fb1", -1.95, 0.25, 0), robot("fb2", 0.25, -1.95, 90), robot("fb3", -1.95, -1.95, 45)]))
    cases.append(ground_case(
        "ground_pattern_at_plus_edge",
        "one robot at x = 1.92 heading 0: base sensor 1 (offset (8,0) cm) lies at x = 2.0, the +x edge "
        "of the arena; the pixel index is the image width, one past the last pixel, and ARGoS stops "
        "with an error",
        [robot("fb1", 1.92, 0.25, 0)], expect_failure=True))
    cases.append(ground_case(
        "ground_pattern_beyond_plus_edge",
        "one robot at y = 1.95 heading 90: its front sensors lie at y = 2.013, beyond the +y edge; "
        "ARGoS stops with an error",
        [robot("fb1", 0.25, 1.95, 90)], expect_failure=True))
    cases.append(ground_case(
        "ground_pattern_far_beyond_minus_edge",
        "one robot at x = -2.7 heading 0, its body outside the arena: its sensors' pixel index is "
        "below -1, which is not a pixel",
        [robot("fb1", -2.7, 0.25, 0)], expect_failure=True))
    # A non-integer metres-to-pixels factor: the 8x8 pattern over a 3x3 m arena (0.375 m pixels).
    b = [-1.5 + 0.375 * k for k in range(9)]
    cases.append(ground_case(
        "ground_pattern_arena_3x3",
        "pattern_8x8.png over a 3x3 m arena (pixels of 0.375 m, factor 8/3): robots at pixel centres, "
        "on boundaries and with sensors a hair either side of a boundary",
        [robot("fb1", b[1] + 0.1875, b[6] + 0.1875, 0), robot("fb2", b[3], b[4], 0),
         robot("fb3", b[5], b[5], 45), robot("fb4", b[2] - 0.063 - 1e-9, b[2] + 0.1875, 0),
         robot("fb5", b[2] - 0.063 + 1e-9, b[3] + 0.1875, 0), robot("fb6", b[6] + 0.01, b[1] + 0.01, -135)],
        arena={"size": [3, 3, 1], "center": [0, 0, 0.5]}))
    # 8-bit greyscale (palette) over an arena whose centre is not the origin.
    cases.append(ground_case(
        "ground_grey_palette_offcentre",
        "grey_6x4.png (8-bit greyscale, read through its palette) over a 3x2 m arena centred at (1,0.5): "
        "ARGoS maps the image as if the arena were centred at the origin (x in [-1.5,1.5], y in [-1,1]), "
        "so the arena's own corner (-0.5,-0.5) reads image pixel (2,1) from the bottom-left; robots at "
        "arena positions x in [-0.45,1.4], y in [-0.45,0.9]",
        [robot("fb1", -0.45, -0.45, 0), robot("fb2", 0.25, 0.25, 0), robot("fb3", 0.75, 0.75, 90),
         robot("fb4", 1.25, -0.25, 0), robot("fb5", 1.0, 0.0, 45), robot("fb6", 0.5, 0.9, 180),
         robot("fb7", 1.4, 0.5, -90)],
        floor=image("grey_6x4.png", 6, 4), arena={"size": [3, 2, 1], "center": [1, 0.5, 0.5]}))
    cases.append(ground_case(
        "ground_grey_palette_offcentre_beyond_image",
        "the same floor and arena with a robot at (2.0,0.25), inside the arena but beyond the image as "
        "ARGoS maps it (x > 1.5): ARGoS stops with an error",
        [robot("fb1", 2.0, 0.25, 0)],
        floor=image("grey_6x4.png", 6, 4), arena={"size": [3, 2, 1], "center": [1, 0.5, 0.5]},
        expect_failure=True))
    cases.append(ground_case(
        "ground_checker_1bit",
        "checker_16x16_1bit.png (1-bit black and white, 0.25 m squares over 4x4 m): robots on square "
        "corners at headings 0, 45, 90 and 22.5, and at square centres",
        [robot("fb1", 0.0, 0.0, 0), robot("fb2", 0.5, 0.0, 45), robot("fb3", -0.5, 0.5, 90),
         robot("fb4", 1.0, -1.0, 22.5), robot("fb5", 0.125, 0.125, 0), robot("fb6", -1.125, 1.375, 135)],
        floor=image("checker_16x16_1bit.png", 16, 16)))
    cases.append(ground_case(
        "ground_rgba",
        "rgba_2x2.png (RGBA, 2 m pixels over 4x4 m): one robot per pixel; alpha is ignored",
        [robot("fb1", -1, 1, 0), robot("fb2", 1, 1, 0), robot("fb3", -1, -1, 0), robot("fb4", 1, -1, 0)],
        floor=image("rgba_2x2.png", 2, 2)))
    cases.append(ground_case(
        "ground_plain_colour_image",
        "plain_1x1.png, one pixel (120,180,60) stretched over the 4x4 m arena (a plain colour floor): "
        "every sensor reads the same grey, including sensors just beyond the -x edge",
        [robot("fb1", 0, 0, 0), robot("fb2", 1.5, -1.2, 77), robot("fb3", -1.95, 1.0, 0)],
        floor=image("plain_1x1.png", 1, 1)))
    cases.append(ground_case(
        "ground_loop_functions_default",
        "<floor source=\"loop_functions\" pixels_per_meter=\"100\"/> with no <loop_functions>: "
        "ARGoS's default loop functions colour the floor WHITE everywhere",
        [robot("fb1", 0, 0, 0), robot("fb2", -1.95, 1.0, 30)],
        floor={"source": "loop_functions", "pixels_per_meter": 100}))
    cases.append(ground_case(
        "ground_no_floor",
        "no <floor> element at all: the ground sensors cannot find a floor and ARGoS stops with an error",
        [robot("fb1", 0, 0, 0)], floor=None, expect_failure=True))
    cases.append(ground_case(
        "ground_pattern_driving",
        "fb1 drives straight along y = 1.25 from x = -1.9 at 20 cm/s (set in init) across pixel "
        "boundaries, fb2 spins in place on the corner (0,0) at 10/-10 cm/s: readings per tick follow the "
        "pose of that tick",
        [robot("fb1", -1.9, 1.25, 0), robot("fb2", 0.0, 0.0, 0)], ticks=30,
        plans={"fb1": [("init", "wheels", 20, 20)], "fb2": [("init", "wheels", 10, -10)]}))
    return {
        "name": "ground_image", "file": "ground_image.json",
        "description": "footbot_motor_ground and footbot_base_ground (rot_z_only) over floors from images "
                       "(<floor source=\"image\">, PNG files in generator/floors/), a plain colour floor, "
                       "the default loop-functions floor and no floor",
        "units": {
            "motor_ground[i].value": "0..1: ToGrayScale(pixel)/255, ToGrayScale = 0.299f*R + 0.587f*G + 0.114f*B in float32",
            "motor_ground[i].offset": "[x, y] cm in the robot frame: (6.3,1.16), (-6.3,1.16), (-6.3,-1.16), (6.3,-1.16)",
            "base_ground[i].value": "0 or 1: grey/255 < 0.5 gives 0, else 1",
            "base_ground[i].offset": "[x, y] cm: (8,0), (4.2,6.5), (0,8), (-4.2,6.5), (-8,0), (-4.2,-6.5), (0,-8), (4.2,-6.5)",
            "pose": "positioning sensor: position [x,y,z] m, orientation quaternion [w,x,y,z], euler_zyx [yaw,pitch,roll] rad",
            "tick": "0 = inside init(), 1 = first step",
        },
        "cases": cases,
    }


# ---------------------------------------------------------------- light

LIGHT_SENSORS = [{"element": "footbot_light", "implementation": "rot_z_only"}, POSITIONING]
LIGHT_ARENA = {"size": [6, 6, 3], "center": [0, 0, 1.5]}


def facing(centre, d, bearing, rel):
    """A robot d metres from `centre` in direction `bearing` (degrees), turned so that the
    centre lies at `rel` degrees in its own frame (0 = straight ahead, CCW positive)."""
    b = math.radians(bearing)
    return centre[0] + d * math.cos(b), centre[1] + d * math.sin(b), bearing + 180 - rel


def ring(centre, spots, first=1):
    """Robots around `centre`: spots are (distance, bearing, relative angle)."""
    return [robot("fb%d" % (first + i), *facing(centre, d, b, rel)) for i, (d, b, rel) in enumerate(spots)]


def light_case(name, description, robots, lights, sensors=LIGHT_SENSORS, devices=("pose", "light"), **kw):
    return case(name, description, robots, sensors, [STEERING], devices, "1-2", 2,
                lights=lights, arena=kw.pop("arena", LIGHT_ARENA), **kw)


def light_family():
    L = (0.0, 0.0)
    cutoff = math.sqrt(2.5 ** 2 - 0.5 ** 2)  # horizontal distance at which the 3D distance is 2.5
    dists = [0.2, 0.5, 1.0, 1.5, 2.0, 2.4, cutoff - 0.01, cutoff + 0.01, 2.8]
    cases = [
        light_case("light_distances",
                   "one light (intensity 1, z = 0.5) at the origin; nine robots facing it at horizontal distances "
                   "0.2 .. 2.8 m (3D distance from the robot's origin at z = 0: sqrt(d^2 + 0.25)), two of them "
                   "either side of the 2.5 m cut-off",
                   ring(L, [(d, 40 * i, 0) for i, d in enumerate(dists)]),
                   [light("light", (0, 0, 0.5))]),
        light_case("light_relative_angles",
                   "one light at (0,0,0.5); thirteen robots 1 m away, turned so that the light lies at 0, 3.75, "
                   "7.5 (sensor 1's axis), 15 (between sensors 1 and 2), 45, 90, 135, 172.5, 180, -3.75, -7.5, -90 "
                   "and -165 degrees in their frame",
                   ring(L, [(1.0, 360 / 13 * i, rel) for i, rel in
                            enumerate([0, 3.75, 7.5, 15, 45, 90, 135, 172.5, 180, -3.75, -7.5, -90, -165])]),
                   [light("light", (0, 0, 0.5))]),
    ]
    for z in (0.0, 0.1, 1.0, 2.0):
        cases.append(light_case(
            "light_height_%s" % z,
            "one light at (0,0,%s); robots facing it at 0.3, 1 and 2 m, one with the light behind it" % z,
            ring(L, [(0.3, 0, 0), (1.0, 90, 0), (2.0, 180, 0), (1.0, 270, 180)]),
            [light("light", (0, 0, z))]))
    for i in (0.0, 0.5, 2.0, 5.0):
        cases.append(light_case(
            "light_intensity_%s" % i,
            "one light of intensity %s at (0,0,0.5); robots facing it at 0.5, 1, 2 and 2.8 m%s" % (
                i, " (a light of intensity 0 is skipped: all readings 0)" if i == 0 else
                " (the distance is divided by the intensity before exp(-2d) and the 2.5 cut-off)"),
            ring(L, [(0.5, 0, 0), (1.0, 90, 30), (2.0, 180, -60), (2.8, 270, 0)]),
            [light("light", (0, 0, 0.5), intensity=i)]))
    cases += [
        light_case("light_none", "no light in the arena: every reading is 0",
                   [robot("fb1", 0, 0, 0)], []),
        light_case("light_two_lights",
                   "lights a (1,0,0.5) and b (0,1,0.5) of intensity 1 and two bright low ones, c (2.4,2.7,0.2) of "
                   "intensity 3 and d (2.4,2.1,0.2) of intensity 4; readings add up (in light id order); fb2 "
                   "sits where a and b are both strong and hides c and d from fb1 (the rays from fb1's origin "
                   "pass through fb2's body below its top), fb3 sits between c and d, whose sum saturates at 1",
                   [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0.5, 45), robot("fb3", 2.4, 2.4, 10)],
                   [light("light_a", (1, 0, 0.5)), light("light_b", (0, 1, 0.5)),
                    light("light_c", (2.4, 2.7, 0.2), intensity=3.0), light("light_d", (2.4, 2.1, 0.2), intensity=4.0)]),
        light_case("light_colours",
                   "two robots, 0.5 and 1 m away, facing each of three lights: red at (0,0,0.5), blue at "
                   "(2,2,0.5), black at (-2,-2,0.5): footbot_light ignores the colour (a black light shines too)",
                   ring(L, [(0.5, 0, 0), (1.0, 60, 0)]) + ring((2.0, 2.0), [(0.5, 180, 0), (1.0, 240, 0)], first=3)
                   + ring((-2.0, -2.0), [(0.5, 0, 0), (1.0, 60, 0)], first=5),
                   [light("light_red", (0, 0, 0.5), "red"), light("light_blue", (2.0, 2.0, 0.5), "blue"),
                    light("light_black", (-2.0, -2.0, 0.5), "black")]),
        light_case("light_occluded_by_tall_box",
                   "a light at (0,0,0.5); fb1 at (-1,0) with a box 0.1x0.4x0.5 at (-0.5,0) between them (occluded); "
                   "fb2 at (1,0) with nothing between (not occluded)",
                   [robot("fb1", -1, 0, 0), robot("fb2", 1, 0, 180)], [light("light", (0, 0, 0.5))],
                   boxes=[box("tall", (0.1, 0.4, 0.5), (-0.5, 0, 0))]),
        light_case("light_low_box",
                   "a light at (0,0,0.5) and boxes 0.1 m high: fb1 at (-1,0) with a low box at (-0.5,0) (the ray "
                   "from fb1's origin at z = 0 is 0.225..0.275 m high there: the light shines over it), fb2 at "
                   "(1,0) with a low box right next to it at x = 0.82 (the ray is 0.08 .. 0.1 m high across it, "
                   "below the top: occluded), fb3 at (0,1) with a 0.24 m box at (0,0.5) (the ray enters its side "
                   "0.225 m high, below the top, and leaves through the top: occluded)",
                   [robot("fb1", -1, 0, 0), robot("fb2", 1, 0, 180), robot("fb3", 0, 1, -90)],
                   [light("light", (0, 0, 0.5))],
                   boxes=[box("low_far", (0.1, 0.4, 0.1), (-0.5, 0, 0)), box("low_near", (0.04, 0.4, 0.1), (0.82, 0, 0)),
                          box("mid", (0.4, 0.1, 0.24), (0, 0.5, 0))]),
        light_case("light_occluded_by_robot",
                   "lights low (z = 0.1) and high (z = 1.0): fb1 at (-1,0) with fb2 in between at (-0.5,0), the "
                   "low light at the origin (occluded: the ray is 0.04 m high at fb2); fb3 at (1.5,-2) with fb4 "
                   "in between at (1.5,-1.5) and the high light at (1.5,-0.5) (the ray is 0.28 m high where it "
                   "meets fb4's body, above its 0.1469 m height: not occluded; the low light is 2.502 m from fb3, "
                   "beyond the 2.5 m cut-off)",
                   [robot("fb1", -1, 0, 0), robot("fb2", -0.5, 0, 0), robot("fb3", 1.5, -2, 90), robot("fb4", 1.5, -1.5, 90)],
                   [light("light_low", (0, 0, 0.1)), light("light_high", (1.5, -0.5, 1.0))]),
        light_case("light_occluded_by_cylinder",
                   "a light at (0,0,0.5); static cylinders between it and fb1 (radius 0.05, height 0.5, at "
                   "(-0.5,0): occluded), fb2 (radius 0.02, height 0.05, at (0.5,0): the ray passes over it) and "
                   "fb3 (radius 0.1, height 0.5, centred 0.12 m off the line at (0.12,-0.5): the line passes "
                   "beside it, not occluded)",
                   [robot("fb1", -1, 0, 0), robot("fb2", 1, 0, 180), robot("fb3", 0, -1, 90)],
                   [light("light", (0, 0, 0.5))],
                   cylinders=[cylinder("cyl_tall", 0.05, 0.5, (-0.5, 0, 0)), cylinder("cyl_low", 0.02, 0.05, (0.5, 0, 0)),
                              cylinder("cyl_beside", 0.1, 0.5, (0.12, -0.5, 0))]),
        light_case("light_generic_sensor",
                   "ARGoS's generic `light` sensor (implementation default) on a foot-bot instead of footbot_light: "
                   "24 rays from the sensors on the body ring (z = 0.06) to each light, reading (I/d)^2, its Lua "
                   "table a plain array of numbers; the robot's own body occludes the lights behind a sensor",
                   ring(L, [(0.5, 0, 0), (1.0, 90, 90), (2.0, 180, 180)]), [light("light", (0, 0, 0.5))],
                   sensors=[{"element": "light", "implementation": "default"}, POSITIONING],
                   devices=("pose", "light_generic")),
        light_case("light_footbot_default_implementation",
                   "<footbot_light implementation=\"default\"/>: footbot_light exists only as rot_z_only and ARGoS "
                   "stops with an error",
                   [robot("fb1", 0, 0, 0)], [light("light", (1, 0, 0.5))],
                   sensors=[{"element": "footbot_light", "implementation": "default"}, POSITIONING],
                   expect_failure=True),
    ]
    return {
        "name": "light", "file": "light.json",
        "description": "footbot_light (rot_z_only; ARGoS has no other footbot_light) and light entities: distance, "
                       "relative angle, height, intensity, several lights, colour, occlusion by boxes, robots and "
                       "cylinders; also ARGoS's generic light sensor on a foot-bot",
        "units": {
            "light[i].value": "0..1, sum over unoccluded lights of exp(-2 * |robot origin -> light| / intensity) * "
                              "max(0, 1 - 2|angle difference|/pi) over the 13 sensors nearest the light's direction; "
                              "0 if |...|/intensity > 2.5; clamped to [0,1]",
            "light[i].angle": "rad, robot frame: 7.5 deg + 15 deg * (i-1), signed-normalised",
            "light_generic[i]": "the generic light sensor's reading of sensor i: sum of (intensity/distance)^2, clamped to [0,1]",
            "lights[].position": "m; the light sensor measures from the robot's origin (z = 0), not from the sensor ring",
            "pose": "positioning sensor: position [x,y,z] m, orientation quaternion [w,x,y,z], euler_zyx [yaw,pitch,roll] rad",
        },
        "cases": cases,
    }


# ---------------------------------------------------------------- camera and LEDs

CAMERA = {"element": "colored_blob_omnidirectional_camera", "implementation": "rot_z_only",
          "medium": "leds", "show_rays": "false"}
LEDS = {"element": "leds", "implementation": "default", "medium": "leds"}
CAMERA_SENSORS = [CAMERA, POSITIONING]
CAMERA_ACTUATORS = [LEDS, STEERING]
CAMERA_DEVICES = ["pose", "camera"]
# The camera's height above the robot's origin, 0.288699733f widened to double, and the half
# side of the square it sees on the ground: height * tan(70 degrees), the default aperture.
CAMERA_Z = 0.288699746131897
HALF_RANGE = CAMERA_Z * math.tan(math.radians(70))
ON = [("init", "cam", "on")]


def lit(colour):
    return [("init", "leds_all", colour)]


camera_case = family_case(CAMERA_SENSORS, CAMERA_ACTUATORS, CAMERA_DEVICES, 2)


def camera_family():
    cases = [
        camera_case("cam_one_robot_red",
                    "fb1 at the origin heading 0 with the camera enabled in init(); fb2 0.5 m ahead with its 13 LEDs "
                    "(12 on the ring, 1 beacon on top) red from init(): the ring LEDs on fb2's far side are hidden "
                    "by fb2's own body",
                    [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0, 0)],
                    {"fb1": ON, "fb2": lit("red")}),
    ]
    colours = ["red", "green", "blue", "yellow", "cyan", "magenta", "orange", "white"]
    spots = [(0.3, 10), (0.5, 55), (0.7, 100), (0.45, 150), (0.6, 200), (0.35, 250), (0.55, 290), (0.75, 330)]
    rs = [robot("fb1", 0, 0, 30)]
    plans = {"fb1": ON}
    for i, ((d, b), col) in enumerate(zip(spots, colours)):
        rid = "fb%d" % (i + 2)
        rs.append(robot(rid, d * math.cos(math.radians(b)), d * math.sin(math.radians(b)), 40 * i))
        plans[rid] = lit(col)
    cases.append(camera_case(
        "cam_colours_distances_angles",
        "fb1 at the origin heading 30 deg; eight robots 0.3 .. 0.75 m away at bearings 10 .. 330 deg, headings "
        "0 .. 280 deg, each lit in its own colour (red, green, blue, yellow, cyan, magenta, orange, white)",
        rs, plans))
    cases.append(camera_case(
        "cam_single_leds",
        "which LED is where: fb2 (0.5 m ahead, heading 0) lights only LED 1, fb3 (0.5 m to the left, heading 90) "
        "only LED 13 (the beacon), fb4 (0.5 m behind, heading 180) lights LEDs 1..12 in twelve colours "
        "(set_single_color(i, ...)), fb5 (0.5 m to the right, heading 0) LED 7 (the ring LED opposite LED 1)",
        [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0, 0), robot("fb3", 0, 0.5, 90), robot("fb4", -0.5, 0, 180),
         robot("fb5", 0, -0.5, 0)],
        {"fb1": ON, "fb2": [("init", "led", 1, "red")], "fb3": [("init", "led", 13, "green")],
         "fb4": [("init", "led", i + 1, c) for i, c in enumerate(
             ["red", "green", "blue", "yellow", "cyan", "magenta", "orange", "white", "purple", "brown",
              "gray50", "10 20 30"])],
         "fb5": [("init", "led", 7, "blue")]}))
    cases.append(camera_case(
        "cam_enable_disable",
        "fb1 never enables its camera (it stays disabled: no blobs); fb3 enables it in step 2 and disables it in "
        "step 5; fb2 between them turns its LEDs red in init(), green in step 3 and blue in step 6: what fb3 "
        "sees at each tick, including after disable()",
        [robot("fb1", -0.4, 0, 0), robot("fb2", 0, 0, 0), robot("fb3", 0.4, 0, 180)],
        {"fb1": [], "fb2": [("init", "leds_all", "red"), (3, "leds_all", "green"), (6, "leds_all", "blue")],
         "fb3": [(2, "cam", "on"), (5, "cam", "off")]}, ticks=8))
    cases.append(camera_case(
        "cam_leds_off",
        "fb2 never sets its LEDs (they start black), fb3 sets them to black, fb4 to red then, in step 2, to "
        "black, fb5 to red: black LEDs are not seen",
        [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0, 0), robot("fb3", 0, 0.5, 0), robot("fb4", -0.5, 0, 0),
         robot("fb5", 0, -0.5, 0)],
        {"fb1": ON, "fb2": [], "fb3": lit("black"), "fb4": [("init", "leds_all", "red"), (2, "leds_all", "black")],
         "fb5": lit("red")}, ticks=4))
    cases.append(camera_case(
        "cam_own_leds",
        "fb1 lights its own LEDs white and sees nothing of them; fb2 0.4 m ahead is lit red",
        [robot("fb1", 0, 0, 0), robot("fb2", 0.4, 0, 0)],
        {"fb1": ON + lit("white"), "fb2": lit("red")}))
    cases.append(camera_case(
        "cam_lights",
        "light entities in the LED medium seen by fb1's camera (at (0,0), heading 0, camera at z = %r): lights at "
        "z = 0.1 (yellow), at exactly the camera's height (red), at z = 0.5 (green), at z = 0.57 and 0.58 (either "
        "side of twice the camera's height; white, purple), a black light and a light of intensity 0 (blue) at "
        "z = 0.1. ARGoS compares the LED's height above the camera with the camera's height above the floor, so "
        "LEDs up to twice the camera's height are seen; black ones are not" % CAMERA_Z,
        [robot("fb1", 0, 0, 0)], {"fb1": ON},
        lights=[light("l_low", (0.4, 0, 0.1), "yellow"), light("l_at_camera", (0, 0.4, CAMERA_Z), "red"),
                light("l_high", (-0.4, 0, 0.5), "green"), light("l_black", (0, -0.4, 0.1), "black"),
                light("l_dark", (0.3, 0.3, 0.1), "blue", intensity=0.0),
                light("l_below_twice", (-0.3, 0.3, 0.57), "white"),
                light("l_above_twice", (-0.3, -0.3, 0.58), "purple")]))
    cases.append(camera_case(
        "cam_lights_grid_z",
        "the LED medium's grid with 4 cells along z (grid_size 4,4,4 over the 1 m high arena: 0.25 m cells): the "
        "camera queries the cells that overlap z in [0, camera height], so of lights at z = 0.2 (red), 0.45 "
        "(green) and 0.55 (blue), all below twice the camera's height, the one in the third cell is not seen",
        [robot("fb1", 0, 0, 0)], {"fb1": ON},
        lights=[light("l_020", (0.4, 0, 0.2), "red"), light("l_045", (0, 0.4, 0.45), "green"),
                light("l_055", (-0.4, 0, 0.55), "blue")],
        media=[{"element": "range_and_bearing", "id": "rab"},
               {"element": "led", "id": "leds", "grid_size": "4,4,4"}]))
    h = HALF_RANGE
    edge = [(h - 0.005, 0), (-(h + 0.005), 0), (0, h - 0.005), (0, -(h + 0.005)), (0.7, 0.7), (-0.78, 0.78),
            (0.3, -(h - 0.001))]
    rs = [robot("fb1", 0, 0, 0)]
    plans = {"fb1": ON}
    for i, (x, y) in enumerate(edge):
        rid = "fb%d" % (i + 2)
        rs.append(robot(rid, x, y, 0))
        plans[rid] = [("init", "led", 13, "red")]
    cases.append(camera_case(
        "cam_range_edge",
        "beacons only (LED 13, red, at the robot's centre): the camera sees the square |dx|, |dy| < height * "
        "tan(aperture) = %r m around it (default aperture 70 deg), not a disc: beacons at dx = half range - 5 mm "
        "(seen) and dx = -(half range + 5 mm) (not), dy = half range - 5 mm (seen) and dy = -(half range + 5 mm) "
        "(not), at (0.7,0.7) and (-0.78,0.78) (inside the square, 0.99 and 1.10 m away: seen) and at "
        "(0.3, -(half range - 1 mm))" % h,
        rs, plans, arena={"size": [4, 4, 1], "center": [0, 0, 0.5]}))
    rs = [robot("fb1", 0, 0, 0, omnidirectional_camera_aperture=80)]
    plans = {"fb1": ON}
    h80 = CAMERA_Z * math.tan(math.radians(80))
    for i, (x, y) in enumerate([(h80 - 0.01, 0), (-(h80 + 0.01), 0), (1.0, 1.0)]):
        rid = "fb%d" % (i + 2)
        rs.append(robot(rid, x, y, 0))
        plans[rid] = [("init", "led", 13, "cyan")]
    cases.append(camera_case(
        "cam_aperture_80",
        "the foot-bot attribute omnidirectional_camera_aperture=\"80\" on fb1: half range %r m; beacons 1 cm "
        "inside it along +x, 1 cm outside it along -x, and at (1,1)" % h80,
        rs, plans, arena={"size": [4, 4, 1], "center": [0, 0, 0.5]}))
    cases.append(camera_case(
        "cam_occlusion",
        "fb1 at the origin; red fb2 at (0.6,0) behind a tall box (0.5 m) at (0.3,0): hidden; green fb3 at (0,0.6) "
        "behind a low box (0.05 m) at (0,0.3): seen over it; blue fb4 at (-0.6,0) behind a box 0.15 m high at "
        "(-0.3,0); yellow fb5 at (0,-0.6) behind fb6 (unlit) at (0,-0.3); magenta fb7 at (0.5,-0.5) behind a "
        "static cylinder (radius 0.05, height 0.5) at (0.25,-0.25)",
        [robot("fb1", 0, 0, 0), robot("fb2", 0.6, 0, 0), robot("fb3", 0, 0.6, 0), robot("fb4", -0.6, 0, 0),
         robot("fb5", 0, -0.6, 0), robot("fb6", 0, -0.3, 0), robot("fb7", 0.5, -0.5, 0)],
        {"fb1": ON, "fb2": lit("red"), "fb3": lit("green"), "fb4": lit("blue"), "fb5": lit("yellow"), "fb6": [],
         "fb7": lit("magenta")},
        boxes=[box("tall", (0.05, 0.3, 0.5), (0.3, 0, 0)), box("low", (0.3, 0.05, 0.05), (0, 0.3, 0)),
               box("mid", (0.05, 0.3, 0.15), (-0.3, 0, 0))],
        cylinders=[cylinder("cyl", 0.05, 0.5, (0.25, -0.25, 0))]))
    cases.append(camera_case(
        "cam_blob_order",
        "blob order: fb1 at (0.02,0.03); four robots in four cells of the LED medium's grid (1 m cells, "
        "4x4x1 over the arena), declared in the order fb5 (0.5,0.5), fb4 (-0.5,0.5), fb3 (0.5,-0.5), "
        "fb2 (-0.5,-0.5), each lit in one colour, and a light at (0.3,0.2,0.1)",
        [robot("fb1", 0.02, 0.03, 0), robot("fb5", 0.5, 0.5, 0), robot("fb4", -0.5, 0.5, 0),
         robot("fb3", 0.5, -0.5, 0), robot("fb2", -0.5, -0.5, 0)],
        {"fb1": ON, "fb5": lit("red"), "fb4": lit("green"), "fb3": lit("blue"), "fb2": lit("yellow")},
        lights=[light("light", (0.3, 0.2, 0.1), "white")]))
    cases.append(camera_case(
        "cam_moving",
        "fb1 spins in place (wheels 5,-5 from init) with its camera on while red fb2 drives past at 10 cm/s "
        "0.4 m away: blob angles and distances per tick",
        [robot("fb1", 0, 0, 0), robot("fb2", -0.3, 0.4, 0)],
        {"fb1": ON + [("init", "wheels", 5, -5)], "fb2": lit("red") + [("init", "wheels", 10, 10)]}, ticks=10))
    return {
        "name": "camera", "file": "camera.json",
        "description": "colored_blob_omnidirectional_camera (rot_z_only, LED medium `leds`) seeing the LEDs of "
                       "other foot-bots (leds actuator) and light entities: colours, distances, angles, "
                       "enable/disable, LEDs off, the range's edge, aperture, occlusion, blob order, timing",
        "units": {
            "camera[i].distance": "cm, horizontal (x,y) distance from the camera to the LED",
            "camera[i].angle": "rad, robot frame (CCW positive, signed), of the LED's horizontal direction",
            "camera[i].color": "[red, green, blue] 0..255 of the LED",
            "camera order": "LED grid cells in order z, then y, then x (x fastest); inside a cell by entity index",
            "leds": "13 per foot-bot: 1..12 on a ring of radius R + 0.005 at z = 0.085, at 15 + 30*(i-1) deg; 13 the "
                    "beacon at the centre, z = 0.174249733",
            "pose": "positioning sensor: position [x,y,z] m, orientation quaternion [w,x,y,z], euler_zyx rad",
            "tick": "0 = inside init(), 1 = first step",
        },
        "cases": cases,
    }


# ---------------------------------------------------------------- positioning

POSE_UNITS = "positioning sensor: position [x,y,z] m; orientation quaternion [w,x,y,z]; euler_zyx = " \
             "orientation:toeulerangles() [z (yaw), y, x] rad"


def positioning_family():
    yaws = [0, 1e-9, -1e-9, 45, 90, 135, 179, 179.9, 179.999999, 180, -180, -179.999999, -179.9, -135, -90,
            181, 270, 359.9, 360, 720.5, -0.5, 30.000000000000004]
    rs = [robot("fb%d" % (i + 1), -1.5 + 0.5 * (i % 7), 1.5 - 0.5 * (i // 7), yaw) for i, yaw in enumerate(yaws)]
    cases = [case(
        "positioning_yaws",
        "22 robots standing still, declared with yaws (XML orientation \"yaw,0,0\", degrees) "
        + ", ".join(repr(y) for y in yaws) + ": the quaternion and the yaw that the positioning sensor gives, "
        "in init() (tick 0, from the robot's initial pose) and at ticks 1 and 2",
        rs, [POSITIONING], [STEERING], ["pose"], "0-2", 2)]
    cases.append(case(
        "positioning_positions",
        "robots at positions with awkward decimals (0.1, -0.3, 1/3, 1e-12, -1.7999999999999998) and at "
        "the arena's edge: the position is echoed exactly, z = 0",
        [robot("fb1", 0.1, -0.3, 10), robot("fb2", 1 / 3, 2 / 3, -20), robot("fb3", 1e-12, -1e-12, 0),
         robot("fb4", -1.7999999999999998, 1.9, 0), robot("fb5", 1.9149632453918457, -1.9149632453918457, 0)],
        [POSITIONING], [STEERING], ["pose"], "0-1", 1))
    return {
        "name": "positioning", "file": "positioning.json",
        "description": "positioning (default): the pose ARGoS reports for robots placed with many yaws, including "
                       "yaws near and beyond +-180 deg",
        "units": {"pose": POSE_UNITS, "tick": "0 = inside init(), 1 = first step"},
        "cases": cases,
    }


# ---------------------------------------------------------------- wheels

WHEEL_SENSORS = [{"element": "differential_steering", "implementation": "default"}, POSITIONING]


wheels_case = family_case(WHEEL_SENSORS, [STEERING], ["pose", "wheels"])


def wheels_family():
    cases = [
        wheels_case("wheels_straight_init",
                    "fb1 sets its wheels to 10,10 cm/s in init() (it moves at tick 1), fb2 at step 1 (it moves "
                    "from tick 2), fb3 never: encoder readings and poses for 10 ticks",
                    [robot("fb1", -1, 1, 0), robot("fb2", -1, 0, 0), robot("fb3", -1, -1, 0)],
                    {"fb1": [("init", "wheels", 10, 10)], "fb2": [(1, "wheels", 10, 10)], "fb3": []}, 10),
        wheels_case("wheels_turning_spinning_reversing",
                    "fb1 turns (10, 5 cm/s, left wheel faster: clockwise), fb2 turns the other way (5, 10), fb3 "
                    "spins in place (5, -5), fb4 reverses (-10, -10), fb5 drives at 30 cm/s heading 135 deg, "
                    "all from init(), for 20 ticks",
                    [robot("fb1", -1.2, 1.2, 0), robot("fb2", 1.2, 1.2, 90), robot("fb3", 0, 0, 30),
                     robot("fb4", 1.2, -1.2, 180), robot("fb5", -0.5, -1.0, 135)],
                    {"fb1": [("init", "wheels", 10, 5)], "fb2": [("init", "wheels", 5, 10)],
                     "fb3": [("init", "wheels", 5, -5)], "fb4": [("init", "wheels", -10, -10)],
                     "fb5": [("init", "wheels", 30, 30)]}, 20),
        wheels_case("wheels_schedule",
                    "one robot: 10,10 in init(), -10,10 at step 5, 0,0 at step 10, 20,-5 at step 12, 7.5,7.5 "
                    "at step 16: each command acts from the next tick",
                    [robot("fb1", 0, 0, 0)],
                    {"fb1": [("init", "wheels", 10, 10), (5, "wheels", -10, 10), (10, "wheels", 0, 0),
                             (12, "wheels", 20, -5), (16, "wheels", 7.5, 7.5)]}, 20),
        wheels_case("wheels_blocked_by_wall",
                    "a static box 0.1 x 2 x 0.5 m whose -x face is at x = R + 0.01; fb1 at the origin drives at "
                    "10 cm/s straight into it, fb2 at (0,-0.6) drives into it at 30 deg and slides along it: "
                    "the encoders report the commanded speed and distance even where the body cannot move",
                    [robot("fb1", 0, 0, 0), robot("fb2", 0, -0.6, 30)],
                    {"fb1": [("init", "wheels", 10, 10)], "fb2": [("init", "wheels", 10, 10)]}, 15,
                    boxes=[box("wall", (0.1, 2.0, 0.5), (R + 0.01 + 0.05, 0, 0))]),
    ]
    return {
        "name": "wheels", "file": "wheels.json",
        "description": "differential_steering as a sensor (wheel encoders) with the differential_steering actuator: "
                       "speeds set in init() and in step(), straight, turning, spinning, reversing, blocked",
        "units": {
            "wheels.velocity_left/right": "cm/s: the wheel speed the actuator last applied (x100 of the entity's m/s)",
            "wheels.distance_left/right": "cm: velocity * the tick length (0.1 s), not the distance actually covered",
            "wheels.axis_length": "cm: distance between the wheels, 14",
            "pose": POSE_UNITS,
            "tick": "0 = inside init(), 1 = first step",
        },
        "cases": cases,
    }


# ---------------------------------------------------------------- range and bearing timing

RAB_SENSORS = [{"element": "range_and_bearing", "implementation": "medium", "medium": "rab", "show_rays": "false"},
               POSITIONING]
RAB_ACTUATORS = [{"element": "range_and_bearing", "implementation": "default"}, STEERING]


rab_case = family_case(RAB_SENSORS, RAB_ACTUATORS, ["pose", "rab"], 4)


def rab_family():
    cases = [
        rab_case("rab_data_set_in_init",
                 "fb1 sets byte 1 to 42 in init() (heard by fb2 from tick 1); fb2 sets byte 2 to 7 in step 1 "
                 "(heard from tick 2); fb3 sets all ten bytes with set_data({...}) in init() and clears them in "
                 "step 2 (zeros heard from tick 3)",
                 [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0, 90), robot("fb3", 0, 0.5, 180)],
                 {"fb1": [("init", "rab", 1, 42)], "fb2": [(1, "rab", 2, 7)],
                  "fb3": [("init", "rab_all", 1, 2, 3, 4, 5, 6, 7, 8, 9, 255), (2, "rab_clear")]}),
        rab_case("rab_values",
                 "set_data(i, v) with v = 255, 3.7 (truncated to 3), 0.9 (0) and set_data(10, 128) then "
                 "set_data(10, 129) in the same step (the last one wins)",
                 [robot("fb1", 0, 0, 0), robot("fb2", 0.6, 0.2, 0)],
                 {"fb1": [("init", "rab", 1, 255), ("init", "rab", 2, 3.7), ("init", "rab", 3, 0.9),
                          ("init", "rab", 10, 128), ("init", "rab", 10, 129)], "fb2": []}, ticks=2),
        rab_case("rab_range_per_sender",
                 "fb1 (rab_range 0.5) and fb2 (rab_range 3) 1 m apart: a message travels as far as its "
                 "sender's range, so fb1 hears fb2 and fb2 does not hear fb1",
                 [robot("fb1", -0.5, 0, 0, rab_range=0.5), robot("fb2", 0.5, 0, 0, rab_range=3)],
                 {"fb1": [("init", "rab", 1, 1)], "fb2": [("init", "rab", 1, 2)]}, ticks=2),
        rab_case("rab_data_size_mismatch",
                 "fb1 and fb3 with rab_data_size 4, fb2 with the default 10: only robots whose message sizes "
                 "match hear each other; fb1's and fb3's packets carry 4 bytes",
                 [robot("fb1", -0.5, 0, 0, rab_data_size=4), robot("fb2", 0, 0.5, 0),
                  robot("fb3", 0.5, 0, 0, rab_data_size=4)],
                 {"fb1": [("init", "rab", 1, 11)], "fb2": [("init", "rab", 1, 22)], "fb3": [("init", "rab", 4, 33)]},
                 ticks=2),
        rab_case("rab_moving",
                 "fb1 drives at 10 cm/s (from init) past fb2, which spins at 5,-5 cm/s: range and bearings per "
                 "tick follow both poses of that tick",
                 [robot("fb1", -0.5, 0.3, 0), robot("fb2", 0, 0, 0)],
                 {"fb1": [("init", "wheels", 10, 10), ("init", "rab", 1, 1)],
                  "fb2": [("init", "wheels", 5, -5), ("init", "rab", 1, 2)]}, ticks=10),
    ]
    return {
        "name": "rab_timing", "file": "rab_timing.json",
        "description": "range_and_bearing (medium `rab`): data set in init() is heard at tick 1, data set in step t "
                       "at tick t+1, set_data forms, clear_data, each sender's own range, message sizes, motion",
        "units": {
            "rab[i].range": "cm between the two RAB points (robot centre, z = 0.1)",
            "rab[i].horizontal_bearing": "rad, receiver frame, CCW positive, [-pi,pi]",
            "rab[i].vertical_bearing": "rad (elevation)",
            "rab[i].data": "the sender's bytes, rab_data_size of them (default 10)",
            "pose": POSE_UNITS,
            "tick": "0 = inside init(), 1 = first step",
        },
        "cases": cases,
    }


# ---------------------------------------------------------------- cylinders and boxes

OBSTACLE_SENSORS = [
    {"element": "footbot_proximity", "implementation": "default", "show_rays": "false"},
    {"element": "footbot_distance_scanner", "implementation": "rot_z_only", "show_rays": "false"},
    {"element": "range_and_bearing", "implementation": "medium", "medium": "rab", "show_rays": "false"},
    POSITIONING,
]
OBSTACLE_ACTUATORS = [
    STEERING,
    {"element": "footbot_distance_scanner", "implementation": "default"},
    {"element": "range_and_bearing", "implementation": "default"},
]
OBSTACLE_DEVICES = ["pose", "proximity", "scanner", "rab"]
LOCK0 = [("init", "scan", "on"), ("init", "scan_angle", 0.0), ("init", "rab_id", 1)]
ARENA8 = {"size": [8, 8, 1], "center": [0, 0, 0.5]}


def slot(i):
    """Where the i-th test robot (or pair) of an obstacle case stands: columns 4 m apart, rows
    1.6 m apart, so that no robot's long-range scanner (1.505 m from its centre) or RAB (range
    0.8 m) reaches another test's robots."""
    return -3.0 + 4.0 * (i // 5), 3.2 - 1.6 * (i % 5)
# Heights just below, at and above each sensor's mounting height (float literals widened).
PROX_Z = 0.05999999865889549      # 0.06f
SCAN_Z = 0.12319986522197723      # 0.123199866f
RAB_Z = 0.10000000149011612       # 0.1f

OBSTACLE_UNITS = {
    "proximity[i]": "{value 0..1, angle rad}: rays at z = 0.06f from the body ring, 0.1f long",
    "scanner": "short_range / long_range lists of {angle rad, distance cm}; rays at z = 0.123199866f; "
               "-1 too close (long range, < 12 cm), -2 nothing",
    "rab[i]": "{data, range cm, horizontal_bearing rad, vertical_bearing rad}; RAB points at z = 0.1f",
    "pose": POSE_UNITS,
    "entity_poses": "from the golden loop functions: after init (tick 0) and after each step, every foot-bot's, "
                    "box's and cylinder's position [x,y,z] and orientation [w,x,y,z]",
    "tick": "0 = inside init(), 1 = first step",
}


def obstacle_case(name, description, robots, ticks=2, plan=LOCK0, devices=OBSTACLE_DEVICES, **kw):
    for r in robots:
        r["attributes"].setdefault("rab_range", 0.8)
    return case(name, description, robots, OBSTACLE_SENSORS, OBSTACLE_ACTUATORS, devices,
                "0-%d" % ticks, ticks, plan=plan, arena=kw.pop("arena", ARENA8), **kw)


def in_front(x, y, gap, radius):
    """The centre of a cylinder of `radius` whose surface is `gap` ahead of a robot at (x, y) heading 0."""
    return (x + R + gap + radius, y, 0)


def cylinder_family():
    cases = []
    specs = [(0.02, 0.5), (0.1, 0.5), (0.3, 0.5), (0.1, 0.05), (0.1, 0.0599999), (0.1, PROX_Z), (0.1, 0.06)]
    rs, cyls = [], []
    for i, (rad, hgt) in enumerate(specs):
        x, y = slot(i)
        rs.append(robot("fb%d" % (i + 1), x, y, 0))
        cyls.append(cylinder("cyl%d" % (i + 1), rad, hgt, in_front(x, y, 0.02, rad)))
    x, y = slot(7)
    rs.append(robot("fb8", x, y, 0))
    cyls.append(cylinder("cyl8", 0.05, 0.5, (x, y + R + 0.03 + 0.05, 0)))
    x, y = slot(8)
    rs.append(robot("fb9", x, y, 0))
    cyls.append(cylinder("cyl9", 0.05, 0.5, (x - R - 0.01 - 0.05, y, 0)))
    cases.append(obstacle_case(
        "cyl_proximity",
        "robots heading 0 with a static cylinder 2 cm ahead of the body: radius/height %s; fb8 with one 3 cm "
        "to its left, fb9 with one 1 cm behind it; the proximity ring is at z = 0.06f = %r, so a cylinder of "
        "height 0.0599999 is not seen and one of height 0.06f or 0.06 is" % (
            ", ".join("%s/%s" % sp for sp in specs), PROX_Z),
        rs, cylinders=cyls))
    rs = [robot("fb1", 0, 0, 0)]
    cyls = [cylinder("front", 0.05, 0.5, (R + 0.15 + 0.05, 0, 0)),
            cylinder("left", 0.1, 0.5, (0, R + 0.8 + 0.1, 0)),
            cylinder("back_low", 0.1, 0.1, (-(R + 0.1 + 0.1), 0, 0)),
            cylinder("right_at_ray", 0.1, SCAN_Z, (0, -(R + 0.5 + 0.1), 0)),
            cylinder("back_far", 0.1, 0.5, (-(R + 0.2 + 0.1), 0.0, 0))]
    cases.append(obstacle_case(
        "cyl_scanner_locked",
        "fb1 at the origin, scanner locked at angle 0 (short range ahead and behind, long range left and "
        "right): a cylinder (r 0.05) 15 cm ahead, one (r 0.1) 80 cm to the left, behind a low one (r 0.1, "
        "height 0.1, under the scanner's z = 0.123199866f) 10 cm away and a tall one 20 cm away, to the right "
        "one whose height is exactly the scanner's ray height %r (seen: the test is inclusive)" % SCAN_Z,
        rs, cylinders=cyls))
    cases.append(obstacle_case(
        "cyl_scanner_rotating",
        "the same cylinders with the scanner rotating (set_rpm(2 pi) in init): 12 short and 12 long readings "
        "per tick for 6 ticks",
        [robot("fb1", 0, 0, 0)], ticks=6, plan=[("init", "scan", "on"), ("init", "scan_rpm", 2 * math.pi)],
        cylinders=[dict(c) for c in cyls]))
    pairs = [("tall", 0.05, 0.5, 0.0), ("low", 0.05, 0.05, 0.0), ("thin", 0.005, 0.5, 0.0),
             ("beside", 0.05, 0.5, 0.051), ("tangent", 0.05, 0.5, 0.05), ("at_rab_height", 0.05, RAB_Z, 0.0),
             ("below_rab_height", 0.05, 0.1, 0.0)]
    rs, cyls = [], []
    for i, (name, rad, hgt, off) in enumerate(pairs):
        x, y = slot(i)
        rs += [robot("fb%d" % (2 * i + 1), x - 0.3, y, 0), robot("fb%d" % (2 * i + 2), x + 0.3, y, 180)]
        cyls.append(cylinder("cyl_" + name, rad, hgt, (x, y + off, 0)))
    cases.append(obstacle_case(
        "cyl_rab_occlusion",
        "pairs of robots 0.6 m apart (rab_range 0.8; pairs stand 1.6 m apart) with a static cylinder "
        "midway: tall (r 0.05, h 0.5: occludes), low (h 0.05: heard over), thin (r 0.005 on the line: "
        "occludes), beside (centre 0.051 m off the line: heard), tangent (centre 0.05 m off, touching the "
        "line), of height exactly 0.1f = %r and of height 0.1 (just below the RAB points at 0.1f)" % RAB_Z,
        rs, cylinders=cyls))
    # Movable cylinders and a movable box pushed by robots.
    cases.append(obstacle_case(
        "cyl_movable_pushed",
        "robots driving at 10 cm/s from init() into movable objects 11.5 cm ahead of their bodies: fb1 into a "
        "cylinder r 0.1 h 0.2 of mass 0.1 kg, fb2 into one of mass 5 kg, fb3 into a box 0.2 x 0.2 x 0.2 of "
        "mass 0.5 kg, fb4 into a cylinder (mass 0.1) whose centre is 6 cm to the left of its path; the "
        "golden loop functions log every object's pose per tick (entity_poses); the robots dump their pose "
        "and proximity readings",
        [robot("fb%d" % (i + 1), *slot(i), 0) for i in range(4)],
        ticks=40, devices=["pose", "proximity"],
        plan=[("init", "wheels", 10, 10), ("init", "scan", "on"), ("init", "scan_angle", 0.0),
              ("init", "rab_id", 1)],
        cylinders=[cylinder("light_cyl", 0.1, 0.2, in_front(*slot(0), 0.115, 0.1), movable=True, mass=0.1),
                   cylinder("heavy_cyl", 0.1, 0.2, in_front(*slot(1), 0.115, 0.1), movable=True, mass=5.0),
                   cylinder("offset_cyl", 0.1, 0.2, (slot(3)[0] + R + 0.115 + 0.1, slot(3)[1] + 0.06, 0),
                            movable=True, mass=0.1)],
        boxes=[box("movable_box", (0.2, 0.2, 0.2), in_front(*slot(2), 0.115, 0.1), movable=True, mass=0.5)],
        loop_functions={"poses": ["foot-bot", "box", "cylinder"]}))
    return {
        "name": "cylinders", "file": "cylinders.json",
        "description": "cylinder entities (static and movable) seen by footbot_proximity, footbot_distance_scanner "
                       "(rot_z_only) and occluding range_and_bearing; movable cylinders and a box pushed by robots",
        "units": OBSTACLE_UNITS,
        "cases": cases,
    }


def boxes_ahead(heights, gap):
    """One robot per slot, heading 0, each with a box 0.1 x 0.4 of the next height `gap` ahead."""
    rs, boxes = [], []
    for i, hgt in enumerate(heights):
        x, y = slot(i)
        rs.append(robot("fb%d" % (i + 1), x, y, 0))
        boxes.append(box("box%d" % (i + 1), (0.1, 0.4, hgt), (x + R + gap + 0.05, y, 0)))
    return rs, boxes


def box_family():
    cases = []
    heights = [0.05, 0.0599999, PROX_Z, 0.06, 0.07, 0.5]
    rs, boxes = boxes_ahead(heights, 0.02)
    cases.append(obstacle_case(
        "box_heights_proximity",
        "robots heading 0 with a box (0.1 x 0.4) 2 cm ahead, heights %s: the proximity rays at z = 0.06f "
        "pass over the lower ones" % ", ".join(repr(h) for h in heights),
        rs, boxes=boxes))
    heights = [0.1, 0.123, 0.1231998, SCAN_Z, 0.1232, 0.13]
    rs, boxes = boxes_ahead(heights, 0.15)
    cases.append(obstacle_case(
        "box_heights_scanner",
        "robots heading 0, scanner locked at 0, with a box 15 cm ahead, heights %s: the scanner's rays at "
        "z = 0.123199866f = %r pass over the lower ones" % (", ".join(repr(h) for h in heights), SCAN_Z),
        rs, boxes=boxes))
    heights = [0.09, 0.1, RAB_Z, 0.1000001, 0.11, 0.5]
    rs, boxes = [], []
    for i, hgt in enumerate(heights):
        x, y = slot(i)
        rs += [robot("fb%d" % (2 * i + 1), x - 0.3, y, 0), robot("fb%d" % (2 * i + 2), x + 0.3, y, 180)]
        boxes.append(box("box%d" % (i + 1), (0.1, 0.3, hgt), (x, y, 0)))
    cases.append(obstacle_case(
        "box_heights_rab",
        "pairs 0.6 m apart (rab_range 0.8) with a box midway, heights %s: the RAB line at z = 0.1f = %r "
        "passes over boxes up to 0.1 (a double just below 0.1f)" % (", ".join(repr(h) for h in heights), RAB_Z),
        rs, boxes=boxes))
    cases.append(obstacle_case(
        "box_rotated",
        "a box 0.3 x 0.3 x 0.5 at the origin turned by 30 deg; fb1 heading 0 faces its corner at 195 deg "
        "(the corner 3 cm ahead of fb1's body); fb2 heading 210 faces the side whose outward normal points "
        "at 30 deg, its body 4 cm from that side's plane, its centre on the line at 45 deg to the normal "
        "through the side's middle",
        [robot("fb1", -(0.15 * math.sqrt(2) * math.cos(math.radians(15))) - R - 0.03,
               -(0.15 * math.sqrt(2) * math.sin(math.radians(15))), 0),
         robot("fb2", 0.15 * math.cos(math.radians(30)) + (R + 0.04) * math.sqrt(2) * math.cos(math.radians(75)),
               0.15 * math.sin(math.radians(30)) + (R + 0.04) * math.sqrt(2) * math.sin(math.radians(75)), 210)],
        boxes=[box("turned", (0.3, 0.3, 0.5), (0, 0, 0), yaw=30)]))
    return {
        "name": "boxes", "file": "boxes.json",
        "description": "boxes lower than, at and higher than each sensor's mounting height (proximity 0.06f, "
                       "scanner 0.123199866f, RAB 0.1f) and a rotated box; lights and the camera over low boxes "
                       "are in light.json (light_low_box) and camera.json (cam_occlusion)",
        "units": OBSTACLE_UNITS,
        "cases": cases,
    }


# ---------------------------------------------------------------- noise

NOISE_TICKS = 2000
NOISE_ATTRIBUTES = {"noise_level", "noise_std_dev", "packet_drop_prob", "pos_noise_range", "angle_noise_range",
                    "axis_noise_range", "vel_noise_range", "dist_noise_range", "noise_range", "bias_avg",
                    "bias_stddev", "factor_avg", "factor_stddev"}


def clean(devices):
    return [{k: v for k, v in d.items() if k not in NOISE_ATTRIBUTES} for d in devices]


def noise_case(name, description, model, robots, sensors, actuators, devices, ticks=NOISE_TICKS,
               stat_devices=None, seed=SEED, **kw):
    """A still scene run for `ticks` ticks with noise, summarised per reading (generate.py's
    noise_summary), plus the same scene without the noise attributes (its tick-1 readings are
    the noise-free values). Only ticks 0..3 are kept as readings."""
    import copy
    noisy = case(name, description, copy.deepcopy(robots), sensors, actuators, devices, "0-%d" % ticks, ticks,
                 seed=seed, **copy.deepcopy(kw))
    reference = case(name + "__noise_free", description, copy.deepcopy(robots), clean(sensors), clean(actuators),
                     devices, "0-3", 3, seed=seed, **copy.deepcopy(kw))
    noisy["noise"] = {"keep_ticks": 3, "model": model, "reference": reference, "stat_devices": stat_devices}
    return noisy


UNIFORM = "reading = clamp(noise-free reading + u, 0, 1) with u drawn uniformly from [-l, l] (l = noise_level), " \
          "one draw per sensor per tick"


def noise_family():
    prox = [{"element": "footbot_proximity", "implementation": "default", "noise_level": "0.05"}, POSITIONING]
    light_s = [{"element": "footbot_light", "implementation": "rot_z_only", "noise_level": "0.05"}, POSITIONING]
    cases = [
        noise_case("noise_proximity",
                   "footbot_proximity noise_level 0.05: fb1 heading 0 with a wall 2 cm ahead (front readings about "
                   "0.45, the rest 0), 2000 ticks",
                   UNIFORM + "; drawn for every sensor, hit or not, so readings of 0 become max(0, u)",
                   [robot("fb1", 0, 0, 0)], prox, [STEERING], ["pose", "proximity"],
                   stat_devices=["proximity"], boxes=[box("wall", (0.1, 1.0, 0.5), (R + 0.02 + 0.05, 0, 0))]),
        noise_case("noise_light",
                   "footbot_light noise_level 0.05: fb1 facing a light 0.5 m ahead at z = 0.5, 2000 ticks",
                   UNIFORM + "; every sensor gets a draw after the lights are summed",
                   [robot("fb1", 0, 0, 0)], light_s, [STEERING], ["pose", "light"], stat_devices=["light"],
                   lights=[light("light", (0.5, 0, 0.5))], arena=LIGHT_ARENA),
        noise_case("noise_light_no_lights",
                   "footbot_light noise_level 0.1 with no light in the arena (ARGoS's other branch), 2000 ticks",
                   UNIFORM + " (here the noise-free reading is 0)",
                   [robot("fb1", 0, 0, 0)],
                   [{"element": "footbot_light", "implementation": "rot_z_only", "noise_level": "0.1"}, POSITIONING],
                   [STEERING], ["pose", "light"], stat_devices=["light"], arena=LIGHT_ARENA),
        noise_case("noise_ground",
                   "footbot_motor_ground and footbot_base_ground noise_level 0.05 over pattern_8x8.png: fb1 on the "
                   "grey-128 pixel, fb2 on grey 127, fb3 on white, fb4 on black, 2000 ticks",
                   "motor: clamp(grey/255 + u, 0, 1), u uniform in [-l, l]; base: (grey/255 + u < 0.5 ? 0 : 1), "
                   "the same draw before the threshold; one draw per sensor per tick",
                   [robot("fb1", 0.75, 0.75, 0), robot("fb2", 0.25, 0.75, 0), robot("fb3", -1.25, 0.25, 0),
                    robot("fb4", -1.75, 0.75, 0)],
                   [{"element": "footbot_motor_ground", "implementation": "rot_z_only", "noise_level": "0.05"},
                    {"element": "footbot_base_ground", "implementation": "rot_z_only", "noise_level": "0.05"},
                    POSITIONING],
                   [STEERING], GROUND_DEVICES, stat_devices=["motor_ground", "base_ground"], floor=PATTERN),
        noise_case("noise_rab_range",
                   "range_and_bearing noise_std_dev 0.05: fb1 and fb2 1 m apart, fb3 0.5 m from fb1 at 90 deg, "
                   "2000 ticks",
                   "the vector to the sender (metres) gets an offset of length g, g ~ Normal(0, noise_std_dev), in the "
                   "direction (inclination ~ Uniform[0, pi], azimuth ~ Uniform[0, 2 pi)), before range (x100 cm), "
                   "bearings and elevation are computed; so range, horizontal and vertical bearing all vary",
                   [robot("fb1", 0, 0, 0), robot("fb2", 1.0, 0, 90), robot("fb3", 0, 0.5, 0)],
                   [{"element": "range_and_bearing", "implementation": "medium", "medium": "rab",
                     "noise_std_dev": "0.05"}, POSITIONING],
                   RAB_ACTUATORS, ["pose", "rab"], stat_devices=["rab"], plan=[("init", "rab_id", 1)]),
        noise_case("noise_rab_drop",
                   "range_and_bearing packet_drop_prob 0.3: three robots in range of each other, 2000 ticks; "
                   "rab#count is the number of packets received per tick",
                   "each packet is dropped independently with probability packet_drop_prob (Bernoulli, drawn "
                   "before any range noise); ranges and bearings unchanged",
                   [robot("fb1", 0, 0, 0), robot("fb2", 0.6, 0, 0), robot("fb3", 0, 0.6, 0)],
                   [{"element": "range_and_bearing", "implementation": "medium", "medium": "rab",
                     "packet_drop_prob": "0.3"}, POSITIONING],
                   RAB_ACTUATORS, ["pose", "rab"], stat_devices=["rab"], plan=[("init", "rab_id", 1)]),
        noise_case("noise_positioning",
                   "positioning pos_noise_range -0.01:0.02, angle_noise_range -0.1:0.1, axis_noise_range -0.05:0.05 "
                   "(all as written; the angle range is read in radians): fb1 yaw 30, fb2 yaw 0, fb3 yaw -120, "
                   "2000 ticks",
                   "position + (u1,u2,u3), each uniform in pos_noise_range; (angle, axis) = orientation.ToAngleAxis() "
                   "(angle 0 and axis +z for the identity); angle += uniform in angle_noise_range (radians); axis += "
                   "three uniforms in axis_noise_range; orientation = FromAngleAxis(angle, axis) with the axis not "
                   "normalised, so the quaternion is not a unit one",
                   [robot("fb1", 0, 0, 30), robot("fb2", 0.5, 0, 0), robot("fb3", 0, 0.5, -120)],
                   [{"element": "positioning", "implementation": "default", "pos_noise_range": "-0.01:0.02",
                     "angle_noise_range": "-0.1:0.1", "axis_noise_range": "-0.05:0.05"}],
                   [STEERING], ["pose"]),
        noise_case("noise_positioning_position_only",
                   "positioning pos_noise_range -0.01:0.01 only: the orientation still goes through ToAngleAxis and "
                   "FromAngleAxis; fb1 yaw 30, fb2 yaw -120, 2000 ticks",
                   "as noise_positioning with the angle and axis ranges empty (0:0)",
                   [robot("fb1", 0, 0, 30), robot("fb2", 0.5, 0, -120)],
                   [{"element": "positioning", "implementation": "default", "pos_noise_range": "-0.01:0.01"}],
                   [STEERING], ["pose"]),
        noise_case("noise_wheels_sensor",
                   "differential_steering sensor vel_noise_range -1:1, dist_noise_range -0.1:0.2: fb1 still, fb2 "
                   "driving 10,10 cm/s (set in init) along y = 1.5, 300 ticks",
                   "velocity_left/right + uniform in vel_noise_range, distance_left/right + uniform in "
                   "dist_noise_range (cm/s, cm), four independent draws per tick, no clamping; the distance is "
                   "computed from the noise-free velocity",
                   [robot("fb1", 0, 0, 0), robot("fb2", 1.9, 1.5, 180)],
                   [{"element": "differential_steering", "implementation": "default", "vel_noise_range": "-1:1",
                     "dist_noise_range": "-0.1:0.2"}, POSITIONING],
                   [STEERING], ["pose", "wheels"], ticks=300, stat_devices=["wheels"],
                   plans={"fb1": [], "fb2": [("init", "wheels", 10, 10)]}),
        noise_case("noise_wheels_actuator",
                   "differential_steering actuator bias_stddev 0.01, factor_stddev 0.1 (bias_avg 0, factor_avg 1): "
                   "fb1..fb4 call set_velocity(10, 10) in init and every step, fb5 only in init, fb6 "
                   "set_velocity(0, 0) every step; the encoder (differential_steering sensor, no noise of its own) "
                   "shows the applied speeds, 300 ticks",
                   "in Init, per wheel: bias = Normal(bias_avg, bias_stddev) (m/s), drawn once per robot; at every "
                   "set_velocity(l, r) with l or r non-zero, per wheel: v = Normal(factor_avg, factor_stddev) * "
                   "(v_cmd/100 + bias) m/s; a call with both zero applies 0 exactly; the speed stays until the next "
                   "call",
                   [robot("fb%d" % (i + 1), -1.5 + 0.6 * i, -1.5, 90) for i in range(6)],
                   [{"element": "differential_steering", "implementation": "default"}, POSITIONING],
                   [{"element": "differential_steering", "implementation": "default", "bias_stddev": "0.01",
                     "factor_stddev": "0.1"}],
                   ["pose", "wheels"], ticks=300, stat_devices=["wheels"],
                   plans={"fb1": [("every", "wheels", 10, 10)], "fb2": [("every", "wheels", 10, 10)],
                          "fb3": [("every", "wheels", 10, 10)], "fb4": [("every", "wheels", 10, 10)],
                          "fb5": [("init", "wheels", 10, 10)], "fb6": [("every", "wheels", 0, 0)]}),
        noise_case("noise_camera",
                   "colored_blob_omnidirectional_camera noise_std_dev 0.05: fb1 sees red fb2 0.5 m ahead and the "
                   "green beacon of fb3 0.7 m to its left, 2000 ticks",
                   "each blob's horizontal vector p (metres) gets an offset of length |p| * g, g ~ Normal(0, "
                   "noise_std_dev), in a direction uniform in [0, 2 pi), before distance (x100 cm) and angle are "
                   "computed; which blobs are seen does not change",
                   [robot("fb1", 0, 0, 0), robot("fb2", 0.5, 0, 0), robot("fb3", 0, 0.7, 0)],
                   [dict(CAMERA, noise_std_dev="0.05"), POSITIONING], CAMERA_ACTUATORS, CAMERA_DEVICES,
                   stat_devices=["camera"],
                   plans={"fb1": ON, "fb2": lit("red"), "fb3": [("init", "led", 13, "green")]}),
        noise_case("noise_scanner",
                   "footbot_distance_scanner noise_range -5:5: ARGoS parses it and creates a random generator, "
                   "but never adds noise: every reading equals the noise-free one (so no channel is listed), "
                   "300 ticks",
                   "none (the attribute is read and ignored)",
                   [robot("fb1", 0, 0, 0)],
                   [{"element": "footbot_distance_scanner", "implementation": "rot_z_only", "noise_range": "-5:5"},
                    POSITIONING],
                   [STEERING, {"element": "footbot_distance_scanner", "implementation": "default"}],
                   ["pose", "scanner"], ticks=300, stat_devices=["scanner"],
                   plan=[("init", "scan", "on"), ("init", "scan_angle", 0.0)],
                   boxes=[box("wall", (0.1, 1.0, 0.5), (R + 0.15 + 0.05, 0, 0))]),
    ]
    return {
        "name": "noise", "file": "noise.json",
        "description": "noise on every device where ARGoS has it: proximity, light, motor and base ground, "
                       "range and bearing (range noise, packet drops), positioning, differential steering "
                       "(sensor and actuator), camera, and the distance scanner's ignored noise_range; "
                       "each case summarised per reading over its ticks (`noise`), with its first ticks kept",
        "units": {
            "noise.robots[id].channels[path]": "statistics of one number of the readings over ticks 1..N: n, mean, "
                                               "std (population), min, max, n_at_min, n_at_max (draws equal to min "
                                               "or max: clamping piles up there), histogram (10 equal bins over "
                                               "[min, max]), noise_free (the same case run without the noise "
                                               "attributes, tick 1)",
            "paths": "device, then 1-based list indices as in Lua: proximity[3].value, rab[1].range, "
                     "camera[2].distance; rab#count / camera#count = list length",
            "noise.robots[id].noise_free_reading": "the noise-free run's tick-1 reading",
            "readings": "ticks 0..3 of the noisy run, as in the other files",
        },
        "cases": cases,
    }


def families():
    return [ground_family(), light_family(), camera_family(), positioning_family(), wheels_family(),
            rab_family(), cylinder_family(), box_family(), noise_family()]
