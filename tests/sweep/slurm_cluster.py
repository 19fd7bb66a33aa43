"""A private one-node SLURM cluster for the job-script tests (tests/sweep/test_slurm.py,
tests/sweep/test_chaos.py): slurm-wlm and munge installed with apt-get when missing, a munged with
its own key and socket, slurmctld and slurmd in the foreground as children of the test, slurm.conf
in the test's work folder (this hostname, N CPUs, free ports, no cgroups)."""
import os
import shutil
import signal
import socket
import subprocess
import time

from checks import check

def have_slurm():
    return all(shutil.which(b) for b in ("slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "scancel", "munged"))


def install_slurm():
    if have_slurm():
        return True
    if os.geteuid() != 0:
        print("slurm-wlm/munge missing and not root: cannot apt-get install them")
        return False
    print("installing slurm-wlm and munge with apt-get (once; may take a minute)", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-qq"],
                ["apt-get", "install", "-y", "-qq", "--no-install-recommends", "slurm-wlm", "munge"]):
        r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            print(f"$ {' '.join(cmd)} failed ({r.returncode}):\n{r.stdout[-2000:]}")
            return False
    return have_slurm()


def free_port():
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


class Cluster:
    def __init__(self, work, ncpu=2, cred_expire=10):
        self.work = work
        self.procs = []
        self.host = socket.gethostname().split(".")[0]
        self.conf = os.path.join(work, "slurm.conf")
        self.env = dict(os.environ, SLURM_CONF=self.conf)
        for k in list(self.env):
            if k.startswith("SLURM_") and k != "SLURM_CONF":
                del self.env[k]
        self.ncpu = ncpu
        self.cred_expire = cred_expire

    def start(self):
        w = self.work
        m = os.path.join(w, "munge")
        os.makedirs(m, mode=0o700)
        key = os.path.join(m, "munge.key")
        with open(key, "wb") as fh:
            fh.write(os.urandom(1024))
        os.chmod(key, 0o400)
        self.sock = os.path.join(m, "munge.sock")
        r = subprocess.run(["munged", "--force", f"--key-file={key}", f"--socket={self.sock}",
                            f"--pid-file={m}/munged.pid", f"--log-file={m}/munged.log", f"--seed-file={m}/munged.seed"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if not check(r.returncode == 0, f"munged started ({r.stdout.strip()})"):
            return False
        self.munged_pid = int(open(f"{m}/munged.pid").read().split()[0])
        for d in ("state", "spool", "log"):
            os.makedirs(os.path.join(w, d), exist_ok=True)
        conf = f"""# one-node test cluster written by tests/sweep/slurm_cluster.py
ClusterName=demtest
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={self.sock},cred_expire={self.cred_expire}
# (cred_expire: also how long a requeued job waits before it starts again; default 120 s)
StateSaveLocation={w}/state
SlurmdSpoolDir={w}/spool/slurmd-%n
SlurmctldPidFile={w}/slurmctld.pid
SlurmdPidFile={w}/slurmd-%n.pid
SlurmctldLogFile={w}/log/slurmctld.log
SlurmdLogFile={w}/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
JobRequeue=1
KillWait=30
MinJobAge=300
SchedulerParameters=sched_interval=2
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.ncpu} State=UNKNOWN
PartitionName=debug Nodes={self.host} Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
"""
        with open(self.conf, "w") as fh:
            fh.write(conf)
        for cmd in (["slurmctld", "-D", "-i", "-f", self.conf], ["slurmd", "-D", "-f", self.conf]):
            log = open(os.path.join(w, "log", os.path.basename(cmd[0]) + ".stdout"), "w")
            self.procs.append(subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT))
            time.sleep(1)
        t0 = time.time()
        state = ""
        while time.time() - t0 < 120:
            if any(p.poll() is not None for p in self.procs):
                break
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], env=self.env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
            state = r.stdout.strip()
            if r.returncode == 0 and state.startswith("idle"):
                break
            time.sleep(1)
        ok = check(state.startswith("idle"), f"slurmctld + slurmd up, node {self.host} idle (sinfo: '{state}')")
        if not ok:
            self.dump_logs()
        return ok

    def run(self, cmd, **kw):
        return subprocess.run(cmd, env=kw.pop("env", self.env), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, **kw)

    def dump_logs(self):
        for f in ("slurmctld.log", "slurmd.log", "slurmctld.stdout", "slurmd.stdout"):
            p = os.path.join(self.work, "log", f)
            if os.path.exists(p):
                print(f"----- {p} (last lines)")
                print("".join(open(p, errors="replace").readlines()[-25:]))

    def stop(self):
        if self.procs:
            self.run(["scontrol", "shutdown"])
        for p in self.procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        if getattr(self, "munged_pid", None):
            try:
                os.kill(self.munged_pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
