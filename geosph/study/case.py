"""Run one case of a study and record how long it took.

    python -m geosph.study.case CASE_DIR -- COMMAND...

runs ``COMMAND`` (the case's ``geosph run ...``) and appends an attempt
to ``CASE_DIR/study_case.json``: the command, when it started, its wall
time and exit status.  A case cut off and resumed has one attempt per
command, so its cost is their sum whatever the scene's own summary says
(a resumed run's ``wall_time_s`` is that of its last process only).

The command runs in a process group of its own: a signal meant for the
study (Ctrl-C in its terminal, SIGTERM) reaches it once, forwarded from here,
and a geosph run stops at a step boundary with its state written (a
second signal would stop it at once, without that state).  This runs on
whichever machine runs the case, local or remote (automan's workers).
"""
import json
import os
import signal
import subprocess
import sys
import time

__all__ = ["RECORD", "read_record", "main"]

#: the record of a case's attempts, in its folder
RECORD = "study_case.json"


def read_record(case_dir):
    """``{"attempts": [...]}`` of a case folder (empty when none)."""
    try:
        with open(os.path.join(case_dir, RECORD)) as f:
            return json.load(f)
    except (FileNotFoundError, ValueError):
        return {"attempts": []}


def _write(case_dir, record):
    path = os.path.join(case_dir, RECORD)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(record, f, indent=2)
    os.replace(tmp, path)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) < 3 or argv[1] != "--":
        sys.stderr.write("usage: python -m geosph.study.case CASE_DIR -- "
                         "COMMAND...\n")
        return 2
    case_dir, command = argv[0], argv[2:]
    os.makedirs(case_dir, exist_ok=True)
    record = read_record(case_dir)
    attempt = dict(command=command, started=time.strftime(
        "%Y-%m-%dT%H:%M:%S"), host=os.uname().nodename, pid=os.getpid(),
        wall_time_s=None, exit=None)
    record["attempts"].append(attempt)
    _write(case_dir, record)
    t0 = time.monotonic()
    proc = subprocess.Popen(command, start_new_session=True)
    forwarded = []

    def forward(signum, frame):
        # once: a second signal would stop a geosph run without its state
        if not forwarded:
            forwarded.append(signum)
            proc.send_signal(signal.SIGTERM)

    signal.signal(signal.SIGTERM, forward)
    signal.signal(signal.SIGINT, forward)
    rc = proc.wait()
    attempt.update(wall_time_s=time.monotonic() - t0, exit=rc)
    _write(case_dir, record)
    return rc


if __name__ == "__main__":
    sys.exit(main())
