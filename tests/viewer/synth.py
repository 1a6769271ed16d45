"""Small synthetic door and valve logs in the examples' format, for the viewer's tests.

The AM approaches the handle (or a spoke), its hook follows the handle (spoke) while the object
turns from 0 to `final_angle`, and it backs off; nothing is simulated.
"""

import json
import math

HEADER = ("time,mode,x,y,z,roll,pitch,yaw,ref_x,ref_y,ref_z,ref_roll,ref_pitch,ref_yaw,"
          "ee_x,ee_y,ee_z,object_angle,object_reference,hook_force,hook_contact,"
          "unwanted_contact,disturbed,wrench_fx,wrench_fy,wrench_fz").split(",")
COSTS = ("pose", "force", "distance", "object", "floor", "contact")
AM = {"body_radius": 0.2, "body_height": 0.3, "rod_length": 0.6, "hook_length": 0.05,
      "rod_radius": 0.0075}


def door_meta(hinge_side="right", heading=0.0):
    return {"object": "door", "hinge": [0.0, 0.0, 0.5], "heading": heading,
            "hinge_side": hinge_side, "width": 0.36, "height": 0.75, "thickness": 0.018,
            "max_angle": math.pi / 2,
            "handle": {"length": 0.16, "standoff": 0.057, "radius": 0.01, "leg_radius": 0.008,
                       "leg_inset": 0.045, "edge_offset": 0.04, "height": 0.375},
            "am": dict(AM), "clock": "simulated", "latency_model": "fixed"}


def valve_meta(spokes=3):
    return {"object": "valve", "centre": [0.0, 0.0, 1.0], "heading": 0.0, "radius": 0.11,
            "rim_section_radius": 0.01, "spokes": spokes, "spoke_radius": 0.01,
            "hub_radius": 0.02, "hub_height": 0.03, "am": dict(AM), "clock": "simulated",
            "latency_model": "fixed"}


def _rot_z(a, v):
    c, s = math.cos(a), math.sin(a)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _smooth(u):
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


def write(path, meta, rows=40, duration=8.0, final_angle=math.pi / 2, vectors=True,
          drop=(), meta_overrides=None):
    """Writes path (CSV) and its _meta.json; returns the times of the four phases
    (approach, insertion, pull, retreat) for snapshots. `drop` removes columns;
    `meta_overrides` changes the metadata written (not the geometry the AM follows)."""
    door = meta["object"] == "door"
    am = meta.get("am", AM)
    header = list(HEADER) + ["cost_" + c for c in COSTS]
    if vectors:
        header += ["hook_fx", "hook_fy", "hook_fz",
                   "disturbance_fx", "disturbance_fy", "disturbance_fz"]
    keep = [c for c in header if c not in drop]
    t_in, t_out = 0.3 * duration, 0.75 * duration
    side = 1.0 if meta.get("hinge_side", "right") == "right" else -1.0
    lines = [",".join(keep)]
    for k in range(rows):
        t = duration * k / (rows - 1)
        u = (t - t_in) / (t_out - t_in)
        angle = final_angle * _smooth(u)
        if door:
            h = meta["handle"]
            heading = meta["heading"]
            # The hook in the gap behind the bar's top, the door turned by `angle`.
            local = (side * (meta["width"] - h["edge_offset"]),
                     0.5 * meta["thickness"] + 0.5 * h["standoff"],
                     h["height"] + 0.5 * h["length"] - 0.01)
            local = _rot_z(side * angle, local)
            g = _rot_z(heading, local)
            grip = (meta["hinge"][0] + g[0], meta["hinge"][1] + g[1], meta["hinge"][2] + g[2])
            yaw = heading - math.pi / 2 + side * angle
        else:
            r = meta["radius"]
            g = _rot_z(meta["heading"] + angle, (r, 0.0, 0.0))
            grip = tuple(meta["centre"][i] + g[i] for i in range(3))
            yaw = meta["heading"] + angle + math.pi
        # Before the insertion the hook comes from 0.5 m out and 0.3 m up; after, it backs off.
        if t < t_in:
            a = 1.0 - _smooth(t / t_in)
        elif t > t_out:
            a = _smooth((t - t_out) / (duration - t_out))
        else:
            a = 0.0
        out = _rot_z(yaw, (-0.5, 0.0, 0.0))
        tip = (grip[0] + a * out[0], grip[1] + a * out[1], grip[2] + 0.3 * a)
        rod = _rot_z(yaw, (am["rod_length"], 0.0, -am["hook_length"]))
        body = (tip[0] - rod[0], tip[1] - rod[1], tip[2] - rod[2])
        roll = 0.05 * math.sin(2.0 * t)
        mode = "approach" if t < t_in else "interaction" if t <= t_out else "retreat"
        if k == rows - 1:
            mode = "done"  # the runtime logs its last period so
        contact = mode == "interaction"
        force = 4.0 * math.sin(math.pi * min(max(u, 0.0), 1.0)) if contact else 0.0
        pull = _rot_z(yaw, (-1.0, 0.0, 0.0))
        disturbed = door is False and 0.45 * duration < t < 0.55 * duration
        row = {
            "time": t, "mode": mode, "x": body[0], "y": body[1], "z": body[2], "roll": roll,
            "pitch": 0.0, "yaw": yaw, "ref_x": body[0] + 0.03, "ref_y": body[1],
            "ref_z": body[2] + 0.02, "ref_roll": 0.0, "ref_pitch": 0.0, "ref_yaw": yaw,
            "ee_x": tip[0], "ee_y": tip[1], "ee_z": tip[2], "object_angle": angle,
            "object_reference": final_angle, "hook_force": force, "hook_contact": int(contact),
            "unwanted_contact": 0, "disturbed": int(disturbed), "wrench_fx": 0.0,
            "wrench_fy": 0.0, "wrench_fz": 0.0,
            "hook_fx": -force * pull[0], "hook_fy": -force * pull[1], "hook_fz": 0.0,
            "disturbance_fx": 3.0 if disturbed else 0.0, "disturbance_fy": 0.0,
            "disturbance_fz": 0.0,
        }
        for i, c in enumerate(COSTS):
            row["cost_" + c] = (i + 1) * (1.0 + math.cos(t + i))
        lines.append(",".join(row[c] if c == "mode" else "%.9g" % row[c] for c in keep))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    stem = path[:-4] if path.endswith(".csv") else path
    with open(stem + "_meta.json", "w") as f:
        json.dump(dict(meta, **(meta_overrides or {})), f)
    return [0.5 * t_in, t_in + 0.02 * duration, 0.5 * (t_in + t_out), duration]
