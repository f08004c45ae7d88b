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


def families():
    """The new families (none yet)."""
    return []
