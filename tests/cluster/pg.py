"""A throwaway PostgreSQL for the cluster's tests and benchmarks: initdb into a temporary
directory, the server on a free loopback port, run as the user 'postgres' when the caller
is root (the server refuses root). Raises Skip when PostgreSQL's server programs are not
installed (`make deps` installs postgresql-15). Stdlib only."""
import atexit
import glob
import os
import pwd
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "api"))
from api_harness import TMP, Failure, Skip, free_port  # noqa: E402


class Postgres:
    """initdb + postgres in TMP on a free port; as the user 'postgres' when run as root
    (the server refuses root)."""

    def __init__(self):
        bins = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
        if not bins:
            raise Skip("PostgreSQL's server is not installed (make deps installs postgresql-15)")
        self.bin = os.path.dirname(bins[-1])
        self.dir = os.path.join(TMP, "pg")
        self.port = free_port()
        self.user = None
        if os.geteuid() == 0:
            self.user = "postgres"
            try:
                pwd.getpwnam(self.user)
            except KeyError:
                raise Skip("running as root and there is no 'postgres' user to run PostgreSQL")
        os.makedirs(self.dir)
        if self.user:
            shutil.chown(TMP, self.user)
            shutil.chown(self.dir, self.user)
        self._run(["initdb", "-D", self.dir, "-A", "trust", "-U", "meshd", "-N"])
        self.running = False
        atexit.register(self.stop, "immediate")  # never left running behind a crashed test
        self.url = f"postgresql://meshd@127.0.0.1:{self.port}/postgres"

    def _cmd(self, args):
        cmd = [os.path.join(self.bin, args[0]), *args[1:]]
        return ["runuser", "-u", self.user, "--", *cmd] if self.user else cmd

    def _run(self, args):
        r = subprocess.run(self._cmd(args), capture_output=True, text=True)
        if r.returncode:
            raise Failure(f"{args[0]} failed: {r.stderr[-800:]}")

    def start(self):
        opts = f"-p {self.port} -k {self.dir} -h 127.0.0.1 -c fsync=off -c max_connections=200"
        self._run(["pg_ctl", "-D", self.dir, "-l", os.path.join(self.dir, "log"), "-o", opts, "-w", "start"])
        self.running = True

    def stop(self, mode="fast"):
        """fast: every session is ended at once, as in a restart of the database's host service"""
        if self.running:
            self._run(["pg_ctl", "-D", self.dir, "-m", mode, "-w", "stop"])
        self.running = False

    def sql(self, query, check=True):
        r = subprocess.run([os.path.join(self.bin, "psql"), "-At", "-X", "-d", self.url, "-c", query],
                           capture_output=True, text=True)
        if r.returncode and check:
            raise Failure(f"psql {query!r}: {r.stderr[-400:]}")
        return r.stdout.strip()
