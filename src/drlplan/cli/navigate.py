"""``drlplan navigate``: drive the navigation stack in closed loop from a start to a goal on a map.

Exit codes: 0 the goal was reached, 1 collision, timeout or stuck (run.json is still written), 2 bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from drlplan.cli.args import non_negative_int, positive_float
from drlplan.cli.sources import MAP_HELP


def cmd_navigate(args) -> int:
    from drlplan.cli.sources import open_problem
    from drlplan.io.atomic import write_json_atomic
    from drlplan.nav.runner import SUCCESS, NavConfig, navigate
    from drlplan.nav.warmup import warm_up
    from drlplan.rl.policy_file import load_default_policy, load_policy

    policy = None
    if args.global_planner == "policy":
        policy = load_policy(args.policy) if args.policy else load_default_policy()
    vehicle = args.vehicle or (policy.sim_config.get("vehicle") if policy is not None else None)
    scenario = open_problem(args.map, args.resolution, vehicle, args.start, args.goal)
    config = NavConfig(knowledge=args.map_knowledge, hidden_obstacles=args.hidden_obstacles,
                       appearing_obstacles=args.appearing_obstacles, global_planner=args.global_planner,
                       local_planner=args.local, tracker=args.tracker, goal_radius=args.goal_radius,
                       goal_yaw_tolerance=args.goal_yaw_tolerance, time_limit=args.time_limit, seed=args.seed)
    pictures = (args.gif, args.plot, args.bag)
    if args.plot:
        from drlplan.viz import picture_format

        picture_format(args.plot)  # a bad name is refused before the run, not after it
    warm_up()  # compile the stack's kernels first, so that the run's compute is the stack's own
    run = navigate(scenario, config, policy=policy, record=any(x is not None for x in pictures))
    frames = run.pop("frames", None)
    run = {"map": str(args.map), "vehicle": scenario.vehicle.name, "start": list(scenario.start),
           "goal": list(scenario.goal), "config": config.as_dict(), **run}
    write_json_atomic(run, args.out)
    written = [args.out]
    if frames is not None:
        from drlplan.nav.picture import save_run_gif, save_run_plot

        if args.plot:
            written.append(str(save_run_plot(scenario, run, frames, args.plot)))
        if args.gif:
            written.append(str(save_run_gif(scenario, run, frames, args.gif)))
        if args.bag:
            from drlplan.io.bag import write_run_bag
            from drlplan.sim.config import SimConfig

            offset = SimConfig(vehicle=scenario.vehicle.name).sensor_offset
            written.append(str(write_run_bag(args.bag, scenario.grid, scenario.vehicle, run, frames,
                                             config.lidar_range, offset)))
    c = run["compute"]
    print(f"{run['status']:8s} {run['time_s']:6.1f} s  {run['distance_m']:6.2f} m  min clearance "
          f"{run['min_clearance_m']:.3f} m  replans {run['replans']}  routes {run['global_sources']}  "
          f"cycle p99 {c['cycle_ms']['p99']:.2f} ms" + (f"  ({run['reason']})" if run["reason"] else ""))
    print("wrote " + ", ".join(written))
    return 0 if run["status"] == SUCCESS else 1


def add_navigate_parser(verbs) -> argparse.ArgumentParser:
    """The ``navigate`` verb's parser."""
    nav = verbs.add_parser("navigate", help="drive the navigation stack (costmap, global route, local planner, "
                                            "tracker, safety gate) in closed loop in the simulator")
    nav.add_argument("--map", required=True, help=MAP_HELP)
    nav.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="metres, radians")
    nav.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="metres, radians")
    nav.add_argument("--vehicle", default=None, help="vehicle preset (default: the policy's car)")
    nav.add_argument("--resolution", type=positive_float, default=None, help="m per cell for maps without one")
    nav.add_argument("--map-knowledge", choices=("full", "none"), default="full",
                     help="full: the robot has the map; none: it knows only the extent")
    nav.add_argument("--hidden-obstacles", type=non_negative_int, default=0,
                     help="obstacles left out of the robot's map")
    nav.add_argument("--appearing-obstacles", type=non_negative_int, default=0,
                     help="obstacles that appear on the robot's path ahead during the run")
    nav.add_argument("--global", dest="global_planner", choices=("policy", "search"), default="policy",
                     help="global route: the policy's (default) or the two-way search")
    nav.add_argument("--policy", default=None, help="policy file for --global policy (default: the shipped one)")
    nav.add_argument("--local", choices=("two-way", "hybrid-astar"), default="two-way", help="local planner")
    nav.add_argument("--tracker", choices=("pure-pursuit", "stanley"), default="pure-pursuit")
    nav.add_argument("--goal-radius", type=positive_float, default=0.3, help="m (default 0.3)")
    nav.add_argument("--goal-yaw-tolerance", type=positive_float, default=None, help="rad (default: not checked)")
    nav.add_argument("--time-limit", type=positive_float, default=100.0, help="s of simulated time (default 100)")
    nav.add_argument("--seed", type=int, default=0, help="seeds the hidden and appearing obstacles")
    nav.add_argument("--out", required=True, help="run.json to write")
    nav.add_argument("--gif", default=None, help="animation of the run")
    nav.add_argument("--plot", default=None, help="picture of the run")
    nav.add_argument("--bag", default=None, help="ROS 2 bag of the run (.mcap file, else a rosbag2 folder): map, "
                                                 "scan, odom, tf, plans with gears, footprint per step")
    nav.set_defaults(func=cmd_navigate)
    return nav
