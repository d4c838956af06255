"""Benchmark: the default design sweep (issue 13) in process, on an embedded LocalCluster of 1
and 2 worker processes, and on a `dask scheduler` + `dask worker --nworkers N` cluster started
here (how a cluster of several machines is used, exercised on one machine).

    python bench/bench_sweep.py [--robot puma560] [--mechanism counterweight] [--limit D]
                                [--modes inprocess,local1,local2,cluster2]

Prints the wall time of each mode, designs per second, and the ratios against the in-process
run measured in the same run; checks that every mode gives the same objectives (bit for bit).
"""
import argparse
import os
import shutil
import socket
import subprocess
import sys
import time

import numpy as np

from gravbal_analysis.analysis import sweep as sw
from gravbal_analysis.analysis.engine import Engine
from gravbal_analysis.analysis.jobs import Jobs
from gravbal_analysis.analysis.requests import Analyzers, make_analyzer


def run(engine, analyzers, robot, mechanism, limit):
    jobs = Jobs(engine)
    spec, cols, X = jobs.sweep_plan(analyzers, robot, mechanism)
    X = X[:limit] if limit else X
    if not engine.inprocess:
        engine.client().run(lambda: None)                    # the cluster is up before timing
        engine.client().wait_for_workers(engine.n_workers if not engine.scheduler else 1)
    t0 = time.perf_counter()
    F, notes = sw.collect(jobs.wait(jobs.sweep_job(spec, X)), len(X))
    return time.perf_counter() - t0, F, len(X)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--robot', default='puma560')
    ap.add_argument('--mechanism', default='counterweight')
    ap.add_argument('--limit', type=int, default=0, help='first D designs only (0: all)')
    ap.add_argument('--modes', default='inprocess,local1,local2,cluster2')
    args = ap.parse_args()
    analyzers = Analyzers()
    analyzers.load(args.robot, make_analyzer)
    out, ref = {}, None
    print(f'{time.strftime("%Y-%m-%d %H:%M")}, {os.cpu_count()} cores, load '
          f'{os.getloadavg()[0]:.1f}: {args.robot} {args.mechanism} default sweep', flush=True)
    for mode in args.modes.split(','):
        procs = []
        try:
            if mode == 'inprocess':
                engine = Engine('inprocess')
            elif mode.startswith('local'):
                engine = Engine('', n_workers=int(mode[5:]))
            else:
                n = int(mode[7:])
                with socket.socket() as s:
                    s.bind(('127.0.0.1', 0))
                    port = s.getsockname()[1]
                dask = shutil.which('dask') or os.path.join(os.path.dirname(sys.executable),
                                                            'dask')
                addr = f'tcp://127.0.0.1:{port}'
                procs.append(subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1',
                                               '--port', str(port), '--no-dashboard'],
                                              stderr=subprocess.DEVNULL))
                procs.append(subprocess.Popen([dask, 'worker', addr, '--nworkers', str(n),
                                               '--nthreads', '1', '--no-dashboard'],
                                              stderr=subprocess.DEVNULL))
                engine = Engine(addr)
                time.sleep(2)
                engine.client().wait_for_workers(n, timeout=120)
            t, F, n_designs = run(engine, analyzers, args.robot, args.mechanism, args.limit)
            engine.close()
        finally:
            for p in reversed(procs):
                p.terminate()
                p.wait(30)
        same = ref is None or np.array_equal(F, ref, equal_nan=True)
        ref = F if ref is None else ref
        out[mode] = t
        print(f'{mode:>10}: {n_designs} designs in {t:7.1f} s = {n_designs / t:6.2f} designs/s'
              f'; same objectives as the first mode: {same}; load {os.getloadavg()[0]:.1f}',
              flush=True)
    base = out.get('inprocess')
    if base:
        for mode, t in out.items():
            print(f'{mode:>10}: {base / t:5.2f} x in process')
    if 'local1' in out and 'local2' in out:
        print(f'scaling 1 -> 2 local workers: {out["local1"] / out["local2"]:.2f} x')


if __name__ == '__main__':
    main()
