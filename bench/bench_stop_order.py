"""What the stop order adds to the nodes' own lossless stop (issue 14): the whole suite
(both simulators at ``--rate``, both balancers, the analyser, the recorder, brought up as
``gravbal up`` does it) runs ``--seconds`` and is then stopped either

* ``ordered``: producers first, each group waited for, the recorder last (``gravbal up``,
  ``gravbal start`` under ros2 launch), or
* ``at_once``: SIGTERM to every node at the same time (what the launch file did before: ros2
  launch's Ctrl-C reaches every process at once).

Counted per run: the states each simulator published and each balancer published (their
stats files) against the JointStates and BalanceTorques in the bag. ``--burners N`` runs N busy
processes beside it (stopped by PID). Not a speed benchmark: the counts are the result.

    source scripts/env.sh && python bench/bench_stop_order.py [--runs 2] [--burners 2]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import yaml  # noqa: E402

ROBOTS = ('puma560', 'delta')
DEPTH = 60000


def one_run(mode: str, seconds: float, rate: float) -> dict:
    import rclpy

    from gravbal_analysis.bag.reader import bag_summary
    from gravbal_analysis.cli.suite import Suite, default_params_file
    tmp = Path(tempfile.mkdtemp(prefix=f'bench_stop_{mode}_'))
    cfg = yaml.safe_load(Path(default_params_file()).read_text())
    for r in ROBOTS:
        cfg[f'/{r}/sim']['ros__parameters'].update(
            rate=rate, qos_depth=DEPTH, stats_path=str(tmp / f'sim_{r}.json'))
        cfg[f'/{r}/balancer']['ros__parameters'].update(
            qos_depth=DEPTH, stats_path=str(tmp / f'bal_{r}.json'))
    cfg['/recorder']['ros__parameters']['qos_depth'] = DEPTH
    params = tmp / 'suite.yaml'
    params.write_text(yaml.safe_dump(cfg))
    suite = Suite(params, tmp / 'out', log_dir=tmp / 'logs')
    suite.start()
    rclpy.init()
    node = rclpy.create_node('bench_stop_order')
    try:
        warnings = suite.wait_ready(node, 120.0)
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            time.sleep(0.1)
            suite.check_alive()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        t_stop = time.monotonic()
        if mode == 'ordered':
            codes = suite.stop()
        else:
            for p in suite.procs.values():
                p.send_signal(signal.SIGTERM)
            codes = {k: p.wait(300) for k, p in suite.procs.items()}
        stop_s = time.monotonic() - t_stop
    counts = {t: n for t, (_, n) in bag_summary(suite.bag_path).items()}
    res = {'mode': mode, 'warnings': warnings, 'codes': codes, 'stop_s': round(stop_s, 1),
           'bag_balance_torques': counts.get('/balance_torque', 0)}
    for r in ROBOTS:
        sim = json.loads((tmp / f'sim_{r}.json').read_text())
        bal = json.loads((tmp / f'bal_{r}.json').read_text())
        res[r] = {'sim_published': sim['published'],
                  'bag_joint_states': counts.get(f'/{r}/joint_states', 0),
                  'balancer_published': bal['published']}
    res['missing_balance_torques'] = (sum(res[r]['balancer_published'] for r in ROBOTS)
                                      - res['bag_balance_torques'])
    res['missing_joint_states'] = sum(res[r]['sim_published'] - res[r]['bag_joint_states']
                                      for r in ROBOTS)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--runs', type=int, default=2, help='runs of each mode')
    ap.add_argument('--burners', type=int, default=0, help='busy processes beside it')
    args = ap.parse_args(argv)
    burners = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
               for _ in range(args.burners)]
    results = []
    try:
        load0 = os.getloadavg()
        for k in range(args.runs):
            for mode in ('ordered', 'at_once'):
                # each mode in its own process: rclpy is initialised once per run
                out = subprocess.run([sys.executable, __file__, '--one', mode, str(args.seconds),
                                      str(args.rate)], capture_output=True, text=True)
                res = json.loads(out.stdout.strip().splitlines()[-1])
                print(json.dumps(res), flush=True)
                results.append(res)
        load1 = os.getloadavg()
    finally:
        for p in burners:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
    print(f'\n{time.strftime("%Y-%m-%d %H:%M")}, {args.burners} burners, load average '
          f'{load0[0]:.1f} -> {load1[0]:.1f}, {args.seconds:g} s at {args.rate:g} Hz per run')
    print('mode      states  torques  missing states  missing torques  stop (s)')
    for r in results:
        n = sum(r[x]['sim_published'] for x in ROBOTS)
        print(f'{r["mode"]:8s} {n:7d} {r["bag_balance_torques"]:8d} {r["missing_joint_states"]:15d}'
              f' {r["missing_balance_torques"]:16d} {r["stop_s"]:9.1f}')
    return 0


if __name__ == '__main__':
    if sys.argv[1:2] == ['--one']:
        print(json.dumps(one_run(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))))
        sys.exit(0)
    sys.exit(main())
