#!/usr/bin/env python3
"""make bench: the cluster's figures (docs/cluster.md), on a throwaway PostgreSQL as in
tests/cluster, replicas of one worker each, everything on 127.0.0.1.

  - submit-to-start latency (the job's started_at - created_at, p50/p99) with 1 and 3
    replicas, one job at a time (an idle cluster: the time a NOTIFY takes to wake a worker
    and the claim);
  - throughput of small jobs (curvature on spot) from 8 clients with 1, 2 and 3 replicas, and
    one daemon alone (no database) for comparison;
  - the database path's cost on one request: bunny curvature through /v1/process, alone
    (in memory, and with --data-dir: the same durable writes as a shared directory) against
    one replica (bodies in the database, or in a shared directory), medians of alternated
    runs, as ratios.

Usage: cluster.py MESHD [MESHES_DIR]. Skips when PostgreSQL's server is not installed.
"""
import os
import statistics
import sys
import threading
import time
from datetime import datetime

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "cluster"))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "api"))
from api_harness import Client, Daemon, Skip  # noqa: E402
from pg import Postgres  # noqa: E402

MESHD = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "build/meshd"
MESHES = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "..", "..", "shared", "meshes")


def read_mesh(name):
    path = os.path.join(MESHES, name)
    if os.path.exists(path):
        return open(path, "rb").read()
    return open(os.path.join(HERE, "..", "tests", "data", "octahedron.obj"), "rb").read()


def t(s):
    return datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ").timestamp()


def start(n, db_url, workers=1, extra=()):
    args = ["--workers", str(workers), "--queue", "10000", *extra] + (["--database", db_url] if db_url else [])
    reps = [Daemon(MESHD, f"bench{i}", args) for i in range(n)]
    for d in reps:
        d.start()
    return reps


def stop(reps):
    for d in reps:
        d.stop()


def wait_job(client, jid):
    while True:
        job = client.get(f"/v1/jobs/{jid}", validate=False).json
        if job["status"] in ("succeeded", "failed", "canceled"):
            return job
        time.sleep(0.002)


def latency(reps, mesh_body, n=100):
    mesh = reps[0].client.post("/v1/meshes", mesh_body, content_type="text/plain").json["id"]
    lat = []
    for i in range(n):
        c = reps[i % len(reps)].client
        jid = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature"}, validate=False).json["id"]
        job = wait_job(c, jid)
        lat.append(1e3 * (t(job["started_at"]) - t(job["created_at"])))
    lat.sort()
    return statistics.median(lat), lat[int(0.99 * (len(lat) - 1))]


def throughput(reps, mesh_body, jobs=240, clients=8):
    mesh = reps[0].client.post("/v1/meshes", mesh_body, content_type="text/plain").json["id"]
    ids, lock = [], threading.Lock()

    def submit(k):
        for i in range(jobs // clients):
            c = Client(reps[(k + i) % len(reps)].port)
            r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature"}, validate=False)
            with lock:
                ids.append((c, r.json["id"]))

    t0 = time.time()
    threads = [threading.Thread(target=submit, args=(k,)) for k in range(clients)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    ends = [t(wait_job(c, jid)["finished_at"]) for c, jid in ids]
    return len(ids) / (max(ends) - t0)


def process_ms(client, body, n):
    out = []
    for _ in range(n):
        t0 = time.monotonic()
        r = client.post("/v1/process?operation=curvature&method=cotan&format=json", body,
                        content_type="text/plain", validate=False)
        assert r.status == 200, r.brief()
        out.append(1e3 * (time.monotonic() - t0))
    return out


def main():
    try:
        pg = Postgres()
        pg.start()
    except Skip as e:
        print(f"cluster bench: skipped: {e}")
        return 0
    spot, bunny = read_mesh("spot.obj"), read_mesh("stanford-bunny.obj")
    print("cluster: replicas of 1 worker each on one PostgreSQL (127.0.0.1); medians")
    for n in (1, 3):
        reps = start(n, pg.url)
        p50, p99 = latency(reps, spot)
        print(f"  submit-to-start latency, {n} replica{'s' if n > 1 else ''}: p50 {p50:.1f} ms, p99 {p99:.1f} ms")
        stop(reps)
    alone = start(1, None)
    base = throughput(alone, spot)
    stop(alone)
    print(f"  throughput, curvature on spot, 8 clients, one daemon alone (1 worker): {base:.0f} jobs/s")
    pg.sql("CREATE DATABASE shared_dir")
    shared_url = pg.url.rsplit("/", 1)[0] + "/shared_dir"
    shared = os.path.join(pg.dir, "..", "bench-shared-dir")
    for n in (1, 2, 3):
        for where, url, extra in (("bodies in the database", pg.url, ()),
                                  ("bodies in a shared directory", shared_url, ("--data-dir", shared))):
            reps = start(n, url, extra=extra)
            rate = throughput(reps, spot)
            stop(reps)
            print(f"  throughput, {n} replica{'s' if n > 1 else ''}, {where}: {rate:.0f} jobs/s "
                  f"({rate / base:.2f}x alone)")
    # the bodies in the database, or in a shared directory (a database of its own: every
    # replica of one database must keep them in the same place)
    # alone with a data dir pays the same durable writes as the shared directory: the
    # difference between those two is what the database path itself costs
    setups = {"alone": start(1, None),
              "alone with --data-dir": start(1, None, extra=("--data-dir", os.path.join(pg.dir, "..", "bench-dir"))),
              "one replica": start(1, pg.url),
              "one replica, bodies in a shared directory": start(1, shared_url, extra=("--data-dir", shared))}
    times = {name: [] for name in setups}
    for _ in range(5):  # alternated, so that the machine's noise falls on all
        for name, reps in setups.items():
            times[name] += process_ms(reps[0].client, bunny, 3)
    base, durable = statistics.median(times["alone"]), statistics.median(times["alone with --data-dir"])
    for name, reps in setups.items():
        stop(reps)
        m = statistics.median(times[name])
        print(f"  bunny curvature through /v1/process, {name}: {m:.1f} ms ({m / base:.2f}x alone, "
              f"{m / durable:.2f}x alone with --data-dir)")
    pg.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
