#!/usr/bin/env python3
"""Write stride's own ANYmal C description from the public reference URDF.

The reference has ~100 links (shells, cameras, drives, dummy links). stride's description keeps
13 moving bodies plus 4 foot frames: every chain of fixed joints is lumped into the body it
hangs from (mass, centre of mass and inertia combined exactly), and every body frame is placed
at its joint and aligned with the base frame at zero joint angles, so joint axes read as plain
x/y. Collision geometry is primitive shapes only. The figures stay ANYbotics' (BSD 3-Clause).

usage: make_anymal_c_urdf.py REFERENCE.urdf OUT.urdf
"""
import sys
import xml.etree.ElementTree as ET
import numpy as np

LEGS = ["LF", "RF", "LH", "RH"]


def rpy_to_R(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def origin_T(el):
    T = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
        T[:3, :3] = rpy_to_R(*rpy)
        T[:3, 3] = xyz
    return T


def main(ref_path, out_path):
    root = ET.parse(ref_path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = root.findall("joint")
    children = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)

    # World pose of every link at zero joint angles, and which moving body it belongs to.
    pose = {"base": np.eye(4)}
    body_of = {"base": "base"}
    moving = {}  # revolute joint name -> (parent body, world pose of joint frame, axis world)

    def walk(link):
        for j in children.get(link, []):
            child = j.find("child").get("link")
            Tj = pose[link] @ origin_T(j)
            pose[child] = Tj
            if j.get("type") == "revolute":
                axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
                lim = j.find("limit")
                moving[j.get("name")] = dict(parent=body_of[link], T=Tj, axis=Tj[:3, :3] @ axis,
                                             lower=float(lim.get("lower")), upper=float(lim.get("upper")),
                                             effort=float(lim.get("effort")), velocity=float(lim.get("velocity")))
                body_of[child] = j.get("name")
            else:
                body_of[child] = body_of[link]
            walk(child)
    walk("base")

    # Lump inertias per body, in world coordinates at zero angles.
    acc = {}
    for name, link in links.items():
        inert = link.find("inertial")
        if inert is None:
            continue
        m = float(inert.find("mass").get("value"))
        T = pose[name] @ origin_T(inert)
        i = inert.find("inertia")
        I = np.array([[float(i.get("ixx")), float(i.get("ixy")), float(i.get("ixz"))],
                      [float(i.get("ixy")), float(i.get("iyy")), float(i.get("iyz"))],
                      [float(i.get("ixz")), float(i.get("iyz")), float(i.get("izz"))]])
        R, c = T[:3, :3], T[:3, 3]
        acc.setdefault(body_of[name], []).append((m, c, R @ I @ R.T))

    def lumped(body, frame_origin):
        items = acc[body]
        m = sum(it[0] for it in items)
        com = sum(it[0] * it[1] for it in items) / m
        I = np.zeros((3, 3))
        for mi, ci, Ii in items:
            d = ci - com
            I += Ii + mi * (d @ d * np.eye(3) - np.outer(d, d))
        return m, com - frame_origin, I

    def fmt(v):
        return " ".join("%.9g" % (0.0 if abs(x) < 1e-12 else x) for x in v)

    def inertial_xml(m, c, I, ind="    "):
        return (f'{ind}<inertial>\n{ind}  <origin xyz="{fmt(c)}" rpy="0 0 0"/>\n'
                f'{ind}  <mass value="{m:.9g}"/>\n'
                f'{ind}  <inertia ixx="{I[0,0]:.9g}" ixy="{I[0,1]:.9g}" ixz="{I[0,2]:.9g}" '
                f'iyy="{I[1,1]:.9g}" iyz="{I[1,2]:.9g}" izz="{I[2,2]:.9g}"/>\n{ind}</inertial>\n')

    def axis_name(a):
        k = int(np.argmax(np.abs(a)))
        assert abs(abs(a[k]) - 1) < 1e-9, a
        v = [0, 0, 0]
        v[k] = int(np.sign(a[k]))
        return " ".join(str(x) for x in v)

    out = []
    out.append('<?xml version="1.0" encoding="utf-8"?>\n')
    out.append("<!-- stride's ANYmal C description, written by tools/urdf/make_anymal_c_urdf.py from the\n"
               "     public ANYmal C simple description: Copyright 2020 ANYbotics, https://www.anybotics.com,\n"
               "     BSD 3-Clause License (see NOTICE.md beside this file). Figures are ANYbotics';\n"
               "     fixed links are lumped, frames re-aligned, geometry reduced to primitives. -->\n")
    out.append('<robot name="anymal_c">\n')
    # MuJoCo's URDF import: take the inertias as given (no mass from geometry).
    out.append('  <mujoco>\n    <compiler inertiafromgeom="false" discardvisual="true" fusestatic="false" angle="radian"/>\n  </mujoco>\n')

    m, c, I = lumped("base", np.zeros(3))
    out.append('  <link name="base">\n' + inertial_xml(m, c, I))
    out.append('    <collision name="base_body">\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
               '      <geometry><box size="0.58 0.14 0.18"/></geometry>\n    </collision>\n')
    for sx in (1, -1):
        for sy in (1, -1):
            out.append(f'    <collision>\n      <origin xyz="{0.2175*sx} {0.07*sy} 0" rpy="0 1.57079632679 0"/>\n'
                       '      <geometry><cylinder length="0.145" radius="0.09"/></geometry>\n    </collision>\n')
    out.append("  </link>\n")

    for leg in LEGS:
        haa, hfe, kfe = (moving[f"{leg}_{n}"] for n in ("HAA", "HFE", "KFE"))
        chain = [("HAA", "HIP", "base", haa, np.zeros(3)), ("HFE", "THIGH", f"{leg}_HIP", hfe, haa["T"][:3, 3]),
                 ("KFE", "SHANK", f"{leg}_THIGH", kfe, hfe["T"][:3, 3])]
        for jn, ln, parent, jd, parent_origin in chain:
            origin = jd["T"][:3, 3]
            body = f"{leg}_{jn}"
            m, c, I = lumped(body, origin)
            out.append(f'  <joint name="{leg}_{jn}" type="revolute">\n    <parent link="{parent}"/>\n'
                       f'    <child link="{leg}_{ln}"/>\n    <origin xyz="{fmt(origin - parent_origin)}" rpy="0 0 0"/>\n'
                       f'    <axis xyz="{axis_name(jd["axis"])}"/>\n'
                       f'    <limit lower="{jd["lower"]:.9g}" upper="{jd["upper"]:.9g}" effort="{jd["effort"]:.9g}" velocity="{jd["velocity"]:.9g}"/>\n'
                       '    <dynamics damping="0" friction="0"/>\n  </joint>\n')
            out.append(f'  <link name="{leg}_{ln}">\n' + inertial_xml(m, c, I))
            if ln == "THIGH":
                knee = kfe["T"][:3, 3] - origin
                mid = 0.5 * knee
                out.append(f'    <collision>\n      <origin xyz="{fmt([0, mid[1], mid[2]])}" rpy="0 0 0"/>\n'
                           f'      <geometry><box size="0.075 0.06 {abs(knee[2]) - 0.02:.6g}"/></geometry>\n    </collision>\n')
            if ln == "SHANK":
                shank_T = pose[f"{leg}_shank_fixed"]
                foot_T = pose[f"{leg}_FOOT"]
                # Foot frame at the centre of the contact sphere (0.0225 above the reference FOOT frame).
                foot_c = foot_T[:3, :3] @ np.array([0, 0, 0.0225]) + foot_T[:3, 3]
                rel = foot_c - origin
                # Shank as a cylinder from the knee drive towards the foot, short of the foot sphere.
                d = rel / np.linalg.norm(rel)
                a = 0.05 * d
                b = rel - 0.06 * d
                rpy = [np.arcsin(-d[1]), np.arctan2(d[0], d[2]), 0.0]
                out.append(f'    <collision>\n      <origin xyz="{fmt(0.5*(a+b))}" rpy="{fmt(rpy)}"/>\n'
                           f'      <geometry><cylinder length="{np.linalg.norm(b-a):.6g}" radius="0.02"/></geometry>\n    </collision>\n')
                out.append("  </link>\n")
                out.append(f'  <joint name="{leg}_FOOT_FIXED" type="fixed">\n    <parent link="{leg}_SHANK"/>\n'
                           f'    <child link="{leg}_FOOT"/>\n    <origin xyz="{fmt(rel)}" rpy="0 0 0"/>\n  </joint>\n')
                out.append(f'  <link name="{leg}_FOOT">\n'
                           '    <collision name="foot">\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
                           '      <geometry><sphere radius="0.03"/></geometry>\n    </collision>\n  </link>\n')
            else:
                out.append("  </link>\n")
    out.append("</robot>\n")
    with open(out_path, "w") as f:
        f.write("".join(out))

    total = sum(it[0] for items in acc.values() for it in items)
    print(f"wrote {out_path}: total mass {total:.4f} kg, {len(moving)} revolute joints")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
