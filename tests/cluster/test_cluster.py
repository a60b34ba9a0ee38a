#!/usr/bin/env python3
"""The cluster: meshd replicas sharing one PostgreSQL (`serve --database URL`).

Starts its own throwaway PostgreSQL (initdb into a temporary directory, run as an
unprivileged user, on a free loopback port), then three replicas on it, and checks what a
client of a cluster relies on: any replica answers for any job and mesh; a load spread over
the replicas ends with every accepted job succeeded, each run once; a replica killed with -9
in the middle of a long job has it finished by another with the same result; a restart of
PostgreSQL in the middle of a load loses no accepted job and shows in /v1/ready; an
Idempotency-Key holds across replicas; a job's event stream on one replica follows a job
running on another.

Usage: test_cluster.py MESHD. Prints "cluster: N passed, N failed, N skipped"; skips (and
passes) when PostgreSQL's server programs are not installed. Stdlib only.
"""
import http.client
import json
import math
import os
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "api"))
from api_harness import Client, Daemon, Skip, expect, expect_problem, poll_job  # noqa: E402
from pg import Postgres  # noqa: E402

MESHD = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "build/meshd"
LEASE = 2  # seconds: short, so that recovery is quick to test


# ---- meshes ----

def grid_obj(n):
    """An n x n grid over a gentle wave: (n - 1)^2 * 2 triangles, an open disk."""
    lines = []
    for i in range(n):
        for j in range(n):
            x, y = i / (n - 1), j / (n - 1)
            lines.append(f"v {x:.6f} {y:.6f} {0.05 * math.sin(9 * x) * math.cos(7 * y):.6f}")
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j + 1
            lines.append(f"f {a} {a + 1} {a + n + 1}\nf {a} {a + n + 1} {a + n}")
    return ("\n".join(lines) + "\n").encode()


OCTAHEDRON = open(os.path.join(os.path.dirname(__file__), "..", "data", "octahedron.obj"), "rb").read()
# long enough to be killed mid-run and to send several progress events (pulses at most 4/s):
# 40 steps lasted under a second once the factorizations got 3x faster
LONG_JOB = {"operation": "smooth", "params": {"method": "implicit", "iterations": 120}}


def upload(client, body):
    r = client.post("/v1/meshes", body, content_type="text/plain")
    expect(r.status == 201, f"upload: {r.brief()}")
    return r.json["id"]


def submit(client, mesh, job, headers=None):
    return client.post_json("/v1/jobs", {"mesh": mesh, **job}, headers=headers)


def replica_of(replicas, job_id):
    """The replica whose log says it started job_id (the last one that did)."""
    found = None
    for d in replicas:
        if f"id={job_id} op=" in d.stderr_text() and "status=running" in d.stderr_text():
            for line in d.stderr_text().splitlines():
                if f"id={job_id}" in line and "status=running" in line:
                    found = d
    return found


def wait_runner(replicas, job_id, timeout=20):
    """The replica that has started job_id, waiting for one to."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        runner = replica_of(replicas, job_id)
        if runner is not None:
            return runner
        time.sleep(0.02)
    raise AssertionError(f"no replica started job {job_id} within {timeout} s")


# ---- the tests ----

def test_any_replica_answers(pg, reps):
    a, b, c = reps
    mesh = upload(a.client, OCTAHEDRON)
    for d in (b, c):
        r = d.client.get(f"/v1/meshes/{mesh}")
        expect(r.status == 200 and r.json["vertices"] == 6, f"mesh from {d.name}: {r.brief()}")
    r = submit(b.client, mesh, {"operation": "curvature"})
    expect(r.status == 202, f"submit on b: {r.brief()}")
    job = poll_job(c.client, r.json["id"], timeout=30)
    expect(job["status"] == "succeeded", f"job polled on c: {job}")
    r = a.client.get(f"/v1/meshes/{job['result']['mesh']}/data?format=ply")
    expect(r.status == 200 and b"mean_curvature" in r.body, f"result from a: {r.brief()}")
    # DELETE through one replica holds on the others, which held it in memory
    expect(a.client.delete(f"/v1/meshes/{mesh}").status == 204, "delete on a")
    for d in (b, c):
        r = d.client.get(f"/v1/meshes/{mesh}")
        expect(r.status == 404, f"deleted mesh still on {d.name}: {r.brief()}")
    for d in reps:
        h = d.client.get("/v1/health").json
        expect(h["database"] == "up", f"{d.name} health: {h}")


def test_expiry_holds_across_replicas(pg, reps):
    """A mesh uploaded through a replica with a short --result-ttl expires on every replica,
    also on one that holds it in memory."""
    short = Daemon(MESHD, "short-ttl", ["--database", pg.url, "--workers", "1", "--result-ttl", "1"])
    short.start()
    try:
        mesh = upload(short.client, OCTAHEDRON)
        r = reps[0].client.get(f"/v1/meshes/{mesh}/data?format=obj")
        expect(r.status == 200, f"fresh mesh on a: {r.brief()}")  # a holds it in memory now
        time.sleep(2.5)
        for d in reps:
            r = d.client.get(f"/v1/meshes/{mesh}")
            expect(r.status == 404, f"expired mesh still on {d.name}: {r.brief()}")
    finally:
        short.stop()


def test_load_300_jobs_16_clients(pg, reps):
    mesh = upload(reps[0].client, OCTAHEDRON)
    accepted, errors = [], []
    lock = threading.Lock()

    def client_thread(k):
        cl = Client(reps[k % 3].port)
        for i in range(300 // 16 + (k < 300 % 16)):
            r = submit(Client(reps[(k + i) % 3].port), mesh, {"operation": "curvature"})
            with lock:
                (accepted if r.status == 202 else errors).append(r.json["id"] if r.status == 202 else r.brief())
        del cl

    threads = [threading.Thread(target=client_thread, args=(k,)) for k in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    expect(not errors, f"{len(errors)} submits refused: {errors[:3]}")
    expect(len(accepted) == 300 and len(set(accepted)) == 300, f"{len(accepted)} accepted")
    deadline = time.monotonic() + 90
    ids = "','".join(accepted)
    while time.monotonic() < deadline:
        left = pg.sql(f"SELECT count(*) FROM meshd_jobs WHERE id IN ('{ids}') AND status <> 'succeeded'")
        if left == "0":
            break
        time.sleep(0.3)
    rows = pg.sql(f"SELECT status, attempts, count(*) FROM meshd_jobs WHERE id IN ('{ids}') "
                  "GROUP BY status, attempts")
    expect(rows == "succeeded|1|300", f"the 300 jobs (status|attempts|count): {rows}")
    ran = {d.name: sum(1 for line in d.stderr_text().splitlines()
                       if "status=running" in line and any(f"id={i} " in line for i in accepted[:60]))
           for d in reps}
    expect(sum(ran.values()) == 60, f"the first 60 jobs started {ran} times (once each expected)")
    expect(sum(1 for n in ran.values() if n) >= 2, f"the work was not spread: {ran}")
    for i in accepted[:5]:
        job = reps[2].client.get(f"/v1/jobs/{i}").json
        expect(job["status"] == "succeeded" and job["result"]["mesh"], f"job {i} on c: {job}")


def test_kill9_mid_job_finished_elsewhere(pg, reps):
    body = grid_obj(200)
    mesh = upload(reps[0].client, body)
    # the reference: the same job run without a kill
    ref = poll_job(reps[0].client, submit(reps[0].client, mesh, LONG_JOB).json["id"], timeout=120)
    expect(ref["status"] == "succeeded", f"reference job: {ref}")
    want = reps[0].client.get(f"/v1/meshes/{ref['result']['mesh']}/data?format=obj").body
    r = submit(reps[1].client, mesh, LONG_JOB)
    expect(r.status == 202, f"submit: {r.brief()}")
    jid = r.json["id"]
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        job = reps[1].client.get(f"/v1/jobs/{jid}").json
        if job["status"] == "running" and job["progress"] > 0.05:
            break
        time.sleep(0.05)
    victim = replica_of(reps, jid)
    expect(victim is not None, "no replica says it runs the job")
    t_kill = time.monotonic()
    victim.kill()
    others = [d for d in reps if d is not victim]
    job = poll_job(others[0].client, jid, timeout=60)
    took = time.monotonic() - t_kill
    expect(job["status"] == "succeeded", f"after the kill: {job}")
    attempts = pg.sql(f"SELECT attempts FROM meshd_jobs WHERE id = '{jid}'")
    expect(attempts == "2", f"attempts {attempts}")
    got = others[1].client.get(f"/v1/meshes/{job['result']['mesh']}/data?format=obj").body
    expect(got == want, "the result after the kill differs from the run without it")
    # lease (2 s) + recovery (1 s) + the rerun itself
    run_s = ref_seconds(ref)
    expect(took < LEASE + 2 + 2 * run_s + 3, f"finished {took:.1f}s after the kill (one run {run_s:.1f}s)")
    victim.restarts += 1
    victim.start()


def ref_seconds(job):
    from datetime import datetime
    f = "%Y-%m-%dT%H:%M:%S.%fZ"
    return (datetime.strptime(job["finished_at"], f) - datetime.strptime(job["started_at"], f)).total_seconds()


def test_postgres_restart_mid_load(pg, reps):
    mesh = upload(reps[0].client, OCTAHEDRON)
    accepted, refused, ready_codes = [], [], set()
    stop = threading.Event()
    lock = threading.Lock()

    def load(k):
        i = 0
        while not stop.is_set():
            try:
                r = submit(reps[(k + i) % 3].client, mesh, {"operation": "smooth"})
            except OSError as e:
                r = None
                with lock:
                    refused.append(repr(e))
            i += 1
            with lock:
                if r is not None and r.status == 202:
                    accepted.append(r.json["id"])
                elif r is not None:
                    refused.append(r.status)
                    if r.status == 503:
                        expect_problem(r, 503, "database-unavailable")
            time.sleep(0.01)

    def probe():
        while not stop.is_set():
            try:
                ready_codes.add(reps[2].client.get("/v1/ready", timeout=5).status)
            except OSError:
                pass
            time.sleep(0.05)

    threads = [threading.Thread(target=load, args=(k,)) for k in range(4)] + [threading.Thread(target=probe)]
    for t in threads:
        t.start()
    time.sleep(1.5)
    pg.stop()
    time.sleep(2.5)
    pg.start()
    time.sleep(2.0)
    stop.set()
    for t in threads:
        t.join()
    expect(503 in ready_codes and 200 in ready_codes, f"/v1/ready answered {sorted(ready_codes)}")
    expect(len(accepted) > 20 and refused, f"{len(accepted)} accepted, {len(refused)} refused")
    ids = "','".join(accepted)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        rows = pg.sql(f"SELECT status, count(*) FROM meshd_jobs WHERE id IN ('{ids}') GROUP BY status")
        if rows == f"succeeded|{len(accepted)}":
            break
        time.sleep(0.3)
    expect(rows == f"succeeded|{len(accepted)}", f"of {len(accepted)} accepted jobs: {rows}")
    for d in reps:  # reconnected within the backoff's longest step (5 s)
        deadline = time.monotonic() + 10
        while (r := d.client.get("/v1/ready")).status != 200 and time.monotonic() < deadline:
            time.sleep(0.1)
        expect(r.status == 200, f"{d.name} not ready 10 s after the restart: {r.brief()}")


def test_idempotency_key_across_replicas(pg, reps):
    mesh = upload(reps[0].client, OCTAHEDRON)
    key = {"Idempotency-Key": f"cluster-{time.time()}"}
    first = submit(reps[0].client, mesh, {"operation": "curvature"}, headers=key)
    again = submit(reps[1].client, mesh, {"operation": "curvature"}, headers=key)
    expect(first.status == 202 and again.status == 202, f"{first.brief()} / {again.brief()}")
    expect(first.json["id"] == again.json["id"], f"two jobs for one key: {first.json['id']}, {again.json['id']}")
    other = submit(reps[2].client, mesh, {"operation": "smooth"}, headers=key)
    expect_problem(other, 422, "idempotency-key-reused")


def test_events_follow_a_job_on_another_replica(pg, reps):
    mesh = upload(reps[0].client, grid_obj(160))
    jid = submit(reps[0].client, mesh, LONG_JOB).json["id"]
    runner = wait_runner(reps, jid)
    watcher = next(d for d in reps if d is not runner)
    conn = http.client.HTTPConnection("127.0.0.1", watcher.port, timeout=60)
    conn.request("GET", f"/v1/jobs/{jid}/events", headers={"Accept": "text/event-stream"})
    resp = conn.getresponse()
    expect(resp.status == 200, f"events on {watcher.name}: {resp.status}")
    events, cur = [], {}
    for raw in resp:
        line = raw.decode().rstrip("\n")
        if not line:
            if "data" in cur:
                events.append((cur.get("event", "message"), json.loads(cur["data"])))
                if cur.get("event") == "end":
                    break
            cur = {}
        elif not line.startswith(":"):
            k, _, v = line.partition(":")
            cur[k] = v.lstrip(" ")
    conn.close()
    kinds = [k for k, _ in events]
    expect(kinds and kinds[-1] == "end" and events[-1][1]["status"] == "succeeded", f"events: {kinds[-3:]}")
    progress = [e["progress"] for k, e in events if k == "progress" and e["status"] == "running"]
    expect(len(progress) >= 5, f"only {len(progress)} progress events from {runner.name} seen on {watcher.name}")
    expect(progress == sorted(progress), f"progress went back: {progress}")


def test_sigterm_answers_waiters_of_jobs_running_elsewhere(pg, reps):
    """A replica shutting down answers its /v1/process waiter of a job that runs on another
    replica with 503 and the job's Location; the job goes on and succeeds there."""
    mesh = upload(reps[0].client, grid_obj(200))
    busy = wait_runner(reps, submit(reps[0].client, mesh, LONG_JOB).json["id"])
    body = grid_obj(200)
    answer = {}

    def process():  # its one worker is busy: another replica claims this job
        q = "operation=smooth&method=implicit&iterations=150&format=json"  # outlasts the first
        answer["r"] = busy.client.post(f"/v1/process?{q}", body, content_type="text/plain", timeout=120)

    th = threading.Thread(target=process)
    th.start()
    jid, deadline = None, time.monotonic() + 20
    while jid is None and time.monotonic() < deadline:
        rows = pg.sql("SELECT id FROM meshd_jobs WHERE status = 'running' AND mesh <> "
                      f"'{mesh}' ORDER BY created DESC LIMIT 1")
        jid = rows or None
        time.sleep(0.05)
    expect(jid is not None, "the /v1/process job never ran")
    expect(replica_of(reps, jid) not in (None, busy), "the /v1/process job runs on the busy replica")
    busy.proc.send_signal(15)
    th.join(60)
    r = answer.get("r")
    expect(r is not None, "no answer to /v1/process from the replica shutting down")
    expect_problem(r, 503, "shutting-down")
    expect(r.header("Location") == f"/v1/jobs/{jid}", f"Location {r.header('Location')}, job {jid}")
    other = next(d for d in reps if d is not busy)
    job = poll_job(other.client, jid, timeout=60)
    expect(job["status"] == "succeeded", f"the job after its waiter's replica stopped: {job}")
    problems = busy.stop(expect_running=False)
    expect(not problems, f"the replica shutting down: {problems}")
    busy.restarts += 1
    busy.start()


TESTS = [test_any_replica_answers, test_expiry_holds_across_replicas, test_load_300_jobs_16_clients,
         test_idempotency_key_across_replicas, test_events_follow_a_job_on_another_replica, test_kill9_mid_job_finished_elsewhere,
         test_sigterm_answers_waiters_of_jobs_running_elsewhere, test_postgres_restart_mid_load]


def main():
    results = []
    try:
        pg = Postgres()
        pg.start()
    except Skip as e:
        print(f"cluster: skipped: {e}")
        print("cluster: 0 passed, 0 failed, 1 skipped")
        return 0
    args = ["--database", pg.url, "--lease", str(LEASE), "--workers", "1", "--queue", "1000"]
    reps = [Daemon(MESHD, name, args) for name in ("a", "b", "c")]
    try:
        for d in reps:
            d.start()
        only = os.environ.get("MESHD_CLUSTER_ONLY", "")  # run the tests whose name has this
        for t in [t for t in TESTS if only in t.__name__]:
            t0 = time.monotonic()
            try:
                t(pg, reps)
                status, msg = "pass", ""
            except Skip as e:
                status, msg = "skip", str(e)
            except Exception as e:  # a failure, or an error in the test
                status, msg = "fail", f"{type(e).__name__}: {e}"
            for d in reps:
                if d.proc is not None and not d.alive():
                    status, msg = "fail", msg + f"; replica {d.name} died: {d.stderr_tail()}"
                    d.restarts += 1
                    d.start()
            results.append(status)
            print(f"  {'ok  ' if status == 'pass' else status.upper()} {t.__name__} "
                  f"({time.monotonic() - t0:.1f}s){': ' + msg if msg else ''}", flush=True)
        for d in reps:
            problems = d.stop()
            results.append("fail" if problems else "pass")
            print(f"  {'ok  ' if not problems else 'FAIL'} replica {d.name} exits 0 on SIGTERM"
                  f"{': ' + '; '.join(problems) if problems else ''}", flush=True)
    finally:
        for d in reps:
            d.kill()
        pg.stop()
    print(f"cluster: {results.count('pass')} passed, {results.count('fail')} failed, "
          f"{results.count('skip')} skipped")
    return 1 if "fail" in results else 0


if __name__ == "__main__":
    sys.exit(main())
