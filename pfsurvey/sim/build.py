"""`simulate_building`: a whole simulated building directory from one seed.

Writes the building directory format (docs/contract.md, `pfsurvey.io.building`)::

    <bdir>/building.toml                       id "sim-<layout>-<seed>", floors F1.., walks
    <bdir>/floors/<F>/floorplan.geojson        walkable, walls (door gaps), rooms, doors
    <bdir>/floors/<F>/reference.parquet        manual grid survey (`pfsurvey.sim.manual`)
    <bdir>/floors/<F>/aps.parquet              true APs of the floor: bssid, ssid, freq_mhz,
                                               ap, floor, x_m, y_m, tx_dbm, path_loss_exp,
                                               wall_db, floor_db
    <bdir>/floors/<F>/furniture.parquet        round tables (x_m, y_m, radius_m): NOT in the
                                               floorplan, but the surveyor avoids them
    <bdir>/walks/<F>_wNN/accel|gyro|mag.parquet  phone-frame sensors at ``rate_hz``
    <bdir>/walks/<F>_wNN/wifi.parquet          scans every 2-4 s (t_ms == scan_t_ms)
    <bdir>/walks/<F>_wNN/truth.parquet         t_ms, x_m, y_m, room at ``truth_rate_hz``
    <bdir>/walks/<F>_wNN/truth_steps.parquet   t_ms, length_m of every true step
    <bdir>/walks/<F>_wNN/walk.toml             true start position/heading/room; ``extra``
                                               holds true_steps, step length, cadence, biases
    <bdir>/walks/<F>_wNN/checkins.parquet      with ``checkins_every_s``: the surveyor's taps
                                               (`pfsurvey.sim.taps.simulate_taps`)

Everything is a deterministic function of ``seed`` (and the arguments): the same call
writes identical bytes. Random streams are independent per purpose, floor and walk
(`numpy.random.SeedSequence`). Walk ``k`` of floor ``f`` starts at ``start_epoch_ms +
(1000 f + k)`` slots of ``max(1 h, duration)``; its route depends on ``walks_per_floor``
(the tour of walk ``k`` is rotated so that the walks of a floor complement each other).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.config.sim import SimConfig
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    floor_dir,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_table,
    write_truth,
    write_walk_toml,
    write_wifi,
)
from pfsurvey.io.checkins import CHECKINS_FILE, write_checkins
from pfsurvey.sim.gsd_writer import gsd_text, sim_georef, sim_taps, write_gsd_log
from pfsurvey.sim.layout import LAYOUTS, make_floor, make_outline
from pfsurvey.sim.magnetic import draw_magnetic_map, magnetometer
from pfsurvey.sim.manual import manual_survey
from pfsurvey.sim.navgraph import build_navgraph
from pfsurvey.sim.sensors import draw_pose, imu
from pfsurvey.sim.streams import SimFloor, stream
from pfsurvey.sim.surveyor import plan_route, walk_route
from pfsurvey.sim.taps import simulate_taps
from pfsurvey.sim.wifi import AccessPoints, place_aps, rss, scan_table, scan_times

__all__ = ["simulate_building", "simulate_walk", "SimFloor", "make_floors", "stream"]


def make_floors(seed: int, floors: int, layout: str, cfg: SimConfig) -> list[SimFloor]:
    """The building's floors (deterministic from ``seed``)."""
    outline = make_outline(layout, stream(seed, "outline"))
    north = float(stream(seed, "north").uniform(0, 2 * np.pi))
    out = []
    for fi in range(floors):
        lay = make_floor(outline, fi, f"F{fi + 1}", stream(seed, "floor", fi), cfg)
        out.append(
            SimFloor(
                lay,
                build_navgraph(lay, cfg),
                draw_magnetic_map(
                    stream(seed, "mag", fi),
                    north,
                    cfg,
                    (lay.width_m, lay.height_m),
                    stream(seed, "dipoles", fi),
                ),
                fi,
                north,
            )
        )
    return out


def simulate_walk(
    floor: SimFloor,
    aps: AccessPoints,
    seed: int,
    walk_index: int,
    n_walks: int,
    duration_s: float,
    rate_hz: int,
    t0_ms: int,
    cfg: SimConfig,
) -> dict:
    """Simulate one walk; returns the tables and metadata to write (no I/O).

    Returns
    -------
    dict with keys accel, gyro, mag ((n, 3) arrays), t_ms ((n,) int64), wifi, truth,
    truth_steps (DataFrames), traj (`Trajectory`), start (x, y, heading, room), extra (dict).
    """
    fi, k = floor.index, walk_index
    lay = floor.layout
    length = duration_s * cfg.speed_max_ms * 1.15 + 60.0
    if floor.planner is not None:
        route = floor.planner.route(k, n_walks, length)
    else:
        route = plan_route(lay, floor.graph, stream(seed, "route", fi, k), k, n_walks, length, cfg)
    traj = walk_route(
        route, duration_s, rate_hz, stream(seed, "walk", fi, k), cfg, furniture=lay.furniture
    )
    if floor.planner is not None:
        floor.planner.check(traj.xy, k)
    pose = draw_pose(traj, rate_hz, stream(seed, "pose", fi, k), cfg)
    accel, gyro, info = imu(traj, pose, rate_hz, stream(seed, "imu", fi, k), cfg)
    mag = magnetometer(floor.mag, traj.xy, pose, stream(seed, "magnoise", fi, k), cfg)
    dt = 1000 // rate_hz
    n = len(traj.t_s)
    t_ms = t0_ms + np.arange(n, dtype=np.int64) * dt

    wrng = stream(seed, "wifi", fi, k)
    st = scan_times(traj.t_s[-1], wrng, cfg)
    idx = np.minimum((st * rate_hz).astype(np.int64), n - 1)
    vals = rss(aps, traj.xy[idx], fi, pose.yaw[idx], lay.walls, wrng, cfg)
    wifi = scan_table(aps, vals, t_ms[idx])

    step = max(1, int(round(rate_hz / cfg.truth_rate_hz)))
    ti = np.arange(0, n, step)
    rooms = (
        pd.Series(lay.room_of(traj.xy[ti, 0], traj.xy[ti, 1])).replace("", np.nan).ffill().bfill()
    )
    truth = pd.DataFrame(
        {
            "t_ms": t_ms[ti],
            "x_m": traj.xy[ti, 0],
            "y_m": traj.xy[ti, 1],
            "room": rooms.astype(str).to_numpy(),
        }
    )
    truth_steps = pd.DataFrame(
        {
            "t_ms": t0_ms + np.round(traj.step_t_s * 1000).astype(np.int64),
            "length_m": traj.step_len_m,
        }
    )
    h0 = float(np.angle(np.exp(1j * traj.heading[0])))
    extra = {
        "true_steps": int(len(traj.step_t_s)),
        "step_length_m": round(float(traj.step_len_m.mean()), 4),
        "cadence_hz": round(traj.cadence_hz, 4),
        "speed_ms": round(traj.step_length0_m * traj.cadence_hz, 4),
        "route_m": round(float(route.length_m), 2),
        "pitch_deg": round(pose.pitch_deg, 3),
        "roll_deg": round(pose.roll_deg, 3),
        "gyro_bias_start_degs": round(info["gyro_bias_start_degs"], 4),
        "gyro_bias_end_degs": round(info["gyro_bias_end_degs"], 4),
    }
    return {
        "accel": accel,
        "gyro": gyro,
        "mag": mag,
        "t_ms": t_ms,
        "wifi": wifi,
        "truth": truth,
        "truth_steps": truth_steps,
        "traj": traj,
        "start": (float(traj.xy[0, 0]), float(traj.xy[0, 1]), h0, str(truth["room"].iloc[0])),
        "extra": extra,
    }


def simulate_building(
    bdir: str | Path,
    seed: int,
    floors: int = 2,
    walks_per_floor: int = 2,
    duration_s: float = 600.0,
    rate_hz: int = 100,
    layout: str = "office",
    cfg: SimConfig | None = None,
    start_heading: str = "withheld",
    on: str | Path | None = None,
    on_floors: list[str] | None = None,
    checkins_every_s: float | None = None,
    checkin_sigma_m: float = 1.0,
    gsd: bool = False,
) -> BuildingMeta:
    """Simulate a building and write it to ``bdir`` in the building directory format.

    Parameters
    ----------
    bdir : path
        Output directory (created; existing files of the same names are replaced).
    seed : int
        Everything written is a deterministic function of the seed and the arguments.
    floors : int
        Number of floors (``F1``..), >= 1.
    walks_per_floor : int
        Walks per floor (``F1_w01``..), >= 0.
    duration_s : float
        Length of each walk, s (>= 20).
    rate_hz : int
        IMU/magnetometer rate, Hz; 1000 must be a multiple of it (100 default, 50 allowed).
    layout : {"office", "loop", "small"}
    cfg : SimConfig, optional
    start_heading : {"withheld", "given"}
        "withheld" (default): walk.toml carries no start heading, as a real surveyor's
        (the true one is kept in its ``extra.true_start_heading_rad``), so the pipeline
        must take it from the compass; "given": walk.toml has the true start heading.
    on : path, optional
        Simulate on the floors of this existing building directory instead of drawing
        offices (`pfsurvey.sim.on_floor`): ``floors`` and ``layout`` are then unused, the
        building id is ``sim-on-<its id>-<seed>``.
    on_floors : list of str, optional
        With ``on``: the floor ids to simulate (default all).
    checkins_every_s : float, optional
        A tap every this many seconds into each walk's ``checkins.parquet``, with the
        tap error of ``cfg.tap_sigma_m`` / ``cfg.tap_dt_sd_s`` and ``cfg.tap_blunder_share``
        mistaken taps off by ``cfg.tap_blunder_m`` (`simulate_taps`); default
        none. The walk's dense truth scores the taps as every other instant.
    checkin_sigma_m : float
        The sigma_m the check-ins declare (as an importer's ``checkins.sigma_m``), m.
    gsd : bool
        Also write each walk as a GetSensorData log, ``<bdir>/gsd/<walk>.txt``
        (`pfsurvey.sim.gsd_writer`; POSI taps every 10 s, floor field the floor's index).
        Every floor gets a georeference either way (`sim_georef`: true north = its
        magnetic north).

    Returns
    -------
    BuildingMeta
    """
    cfg = cfg or SimConfig()
    if start_heading not in ("withheld", "given"):
        raise ValueError(f"start_heading must be 'withheld' or 'given', got {start_heading!r}")
    if layout not in LAYOUTS and on is None:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    if int(rate_hz) != rate_hz or rate_hz <= 0 or 1000 % int(rate_hz):
        raise ValueError(f"rate_hz must divide 1000 (e.g. 100 or 50), got {rate_hz}")
    if floors < 1 or walks_per_floor < 0:
        raise ValueError("need floors >= 1 and walks_per_floor >= 0")
    if duration_s < 20:
        raise ValueError(f"duration_s must be at least 20 s, got {duration_s}")
    if checkins_every_s is not None and not checkins_every_s > 0:
        raise ValueError(f"checkins_every_s must be > 0 s, got {checkins_every_s}")
    rate_hz = int(rate_hz)
    bdir = Path(bdir)
    bid = f"sim-{layout}-{int(seed)}"
    if on is not None:
        from pfsurvey.sim.on_floor import make_floors_on

        bid, sim_floors = make_floors_on(on, on_floors, seed, cfg)
        layout = "on"
    else:
        sim_floors = make_floors(seed, floors, layout, cfg)
    aps = place_aps([f.layout for f in sim_floors], stream(seed, "aps"), cfg)
    floor_ids = [f.layout.floor for f in sim_floors]
    ap_table = aps.table(floor_ids)
    walks = []
    slot_ms = int(max(3600.0, float(duration_s)) * 1000)
    georefs = {f.layout.floor: sim_georef(float(np.degrees(f.north_rad))) for f in sim_floors}
    if on is not None:
        from pfsurvey.io.building import read_building

        # a real floor keeps where it lies on the Earth
        georefs.update({k: g for k, g in read_building(on).georef if k in georefs})
    for f in sim_floors:
        lay = f.layout
        fdir = floor_dir(bdir, lay.floor)
        write_floorplan(
            fdir / "floorplan.geojson",
            lay.walkable,
            lay.walls,
            rooms=[(r.name, r.polygon) for r in lay.rooms],
            doors=[(d.line, (d.room, d.other)) for d in lay.doors]
            + list(lay.extra.get("doors", ())),
            properties={
                "floor": lay.floor,
                "width_m": round(lay.width_m, 6),
                "height_m": round(lay.height_m, 6),
                "layout": layout,
                "source": "sim",
                **lay.extra.get("properties", {}),
            },
        )
        write_table(
            fdir / "aps.parquet",
            ap_table[ap_table["floor"] == lay.floor],
            units={
                "freq_mhz": "MHz",
                "x_m": "m",
                "y_m": "m",
                "tx_dbm": "dBm",
                "wall_db": "dB",
                "floor_db": "dB",
            },
        )
        write_table(
            fdir / "furniture.parquet",
            pd.DataFrame(lay.furniture, columns=["x_m", "y_m", "radius_m"]),
            units={"x_m": "m", "y_m": "m", "radius_m": "m"},
        )
        ref = manual_survey(
            lay, f.index, aps, stream(seed, "manual", f.index), cfg.start_epoch_ms - 86_400_000, cfg
        )
        write_table(
            fdir / "reference.parquet",
            ref,
            units={"x_m": "m", "y_m": "m", "rssi_dbm": "dBm", "t_ms": "ms"},
        )
        for k in range(walks_per_floor):
            wid = f"{lay.floor}_w{k + 1:02d}"
            t0 = cfg.start_epoch_ms + (1000 * f.index + k) * slot_ms
            w = simulate_walk(f, aps, seed, k, walks_per_floor, float(duration_s), rate_hz, t0, cfg)
            wd = walk_dir(bdir, wid)
            for sensor in ("accel", "gyro", "mag"):
                write_sensor(wd / f"{sensor}.parquet", sensor, w["t_ms"], w[sensor])
            write_wifi(wd / "wifi.parquet", w["wifi"])
            write_truth(wd / "truth.parquet", w["truth"])
            taps = None
            if checkins_every_s is not None:
                taps = simulate_taps(
                    w["truth"],
                    checkins_every_s,
                    cfg.tap_sigma_m,
                    cfg.tap_dt_sd_s,
                    stream(seed, "taps", f.index, k),
                    declared_sigma_m=checkin_sigma_m,
                    blunder_share=cfg.tap_blunder_share,
                    blunder_m=cfg.tap_blunder_m,
                    inside=lay.walkable,
                )
                if len(taps):
                    write_checkins(wd / CHECKINS_FILE, taps)
            write_table(
                wd / "truth_steps.parquet", w["truth_steps"], units={"t_ms": "ms", "length_m": "m"}
            )
            x0, y0, h0, room0 = w["start"]
            write_walk_toml(
                wd / "walk.toml",
                WalkMeta(
                    id=wid,
                    floor=lay.floor,
                    start_x_m=round(x0, 6),
                    start_y_m=round(y0, 6),
                    start_heading_rad=round(h0, 6) if start_heading == "given" else None,
                    start_room=room0,
                    truth_kind="dense",
                    source="sim",
                    extra={
                        "seed": int(seed),
                        "layout": layout,
                        "true_start_heading_rad": round(h0, 6),
                        **w["extra"],
                    },
                ),
            )
            walks.append((wid, lay.floor))
            if gsd:
                text = gsd_text(
                    w["t_ms"],
                    w["accel"],
                    w["gyro"],
                    w["mag"],
                    w["wifi"],
                    _posi_taps(w["truth"], taps if checkins_every_s is not None else None),
                    georefs[lay.floor],
                    str(f.index),
                    bid,
                )
                write_gsd_log(bdir / "gsd" / f"{wid}.txt", text)
    meta = BuildingMeta(
        id=bid,
        floors=tuple(floor_ids),
        walks=tuple(walks),
        north_deg=tuple(
            (f.layout.floor, round(float(np.degrees(f.north_rad)), 6)) for f in sim_floors
        ),
        georef=tuple(georefs.items()),
    )
    write_building_toml(bdir, meta)
    return dataclasses.replace(meta, root=bdir.resolve())


def _posi_taps(truth: pd.DataFrame, taps: pd.DataFrame | None) -> pd.DataFrame:
    """The taps a simulated GetSensorData log carries as POSI lines: the start (exact, as
    walk.toml gives it), then the simulated check-ins with their tap errors when there are
    any, else the truth every 10 s (`sim_taps`)."""
    if taps is None or not len(taps):
        return sim_taps(truth)
    cols = ["t_ms", "x_m", "y_m"]
    return pd.concat([truth.iloc[:1][cols], taps[cols]], ignore_index=True)
