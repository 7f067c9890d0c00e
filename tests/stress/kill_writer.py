#!/usr/bin/python3
"""Atomic writes, proven by killing the writer.

  kill_writer.py TOONKIT OUT_DIR [KILLS]

`toonkit render` overwrites an existing PNG (-o) and EXR (--aovs); this
kills it with SIGKILL at random moments spread over its whole run, KILLS
times per format (default 200), and checks after every kill that the file
is byte for byte the old one or the whole new one, never a mix, a truncation
or a missing file. A temporary file a killed writer leaves in the folder is
allowed (nothing can clean up after SIGKILL), but it must never carry the
output's name. Every so often the render is left to finish, so the new file
is the one being overwritten next time too.
"""
import os
import random
import re
import signal
import subprocess
import sys
import time


# OpenImageIO stamps an EXR header with the time of writing; two renders of
# one frame differ only there, so that field is blanked before comparing.
DATETIME = re.compile(rb"\d{4}:\d\d:\d\d \d\d:\d\d:\d\d")


def comparable(data):
    return None if data is None else DATETIME.sub(b"0000:00:00 00:00:00", data)


def render(toonkit, args):
    return subprocess.Popen([toonkit, "render"] + args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main(argv):
    toonkit, out = argv[1], argv[2]
    kills = int(argv[3]) if len(argv) > 3 else 200
    os.makedirs(out, exist_ok=True)
    rng = random.Random(9)
    failures = 0
    for fmt in ("png", "exr"):
        target = os.path.join(out, f"kill.{fmt}")
        # Two renders of different sizes: the old file and the new one.
        def args_for(path, size):
            common = ["--width", str(size[0]), "--height", str(size[1])]
            if fmt == "png":
                return ["-o", path] + common
            return ["-o", os.path.join(out, "ignored.png"), "--aovs", path] + common
        versions = {}
        for name, size in (("old", (160, 120)), ("new", (480, 360))):
            path = os.path.join(out, f"{name}.{fmt}")
            start = time.monotonic()
            if render(toonkit, args_for(path, size)).wait() != 0:
                print(f"kill_writer: the {name} {fmt} render failed")
                return 1
            versions[name] = (comparable(open(path, "rb").read()), time.monotonic() - start)
        old, new = versions["old"][0], versions["new"][0]
        run_time = versions["new"][1]
        seen = {"old": 0, "new": 0}
        with open(target, "wb") as f:
            f.write(old)
        for k in range(kills):
            p = render(toonkit, args_for(target, (480, 360)))
            # Anywhere in the run, including before it starts writing and
            # after it has (nearly) finished.
            time.sleep(rng.uniform(0.0, 1.1 * run_time))
            p.send_signal(signal.SIGKILL)
            p.wait()
            data = comparable(open(target, "rb").read()) if os.path.exists(target) else None
            if data == old:
                seen["old"] += 1
            elif data == new:
                seen["new"] += 1
                with open(target, "wb") as f:  # back to the old one, so the next kill can catch a mix
                    f.write(old)
            else:
                failures += 1
                print(f"kill_writer: {fmt} kill {k}: the output is "
                      f"{'missing' if data is None else f'{len(data)} bytes, neither the old nor the new file'}")
                with open(target, "wb") as f:
                    f.write(old)
        left = [n for n in os.listdir(out) if n not in (f"kill.{fmt}", f"old.{fmt}", f"new.{fmt}", "ignored.png")
                and n.startswith("kill")]
        print(f"kill_writer: {fmt}: {kills} kills over a {run_time:.2f} s render: old file {seen['old']} times, "
              f"whole new file {seen['new']} times, {kills - seen['old'] - seen['new']} broken; "
              f"{len(left)} temporary files left by killed writers")
        for n in os.listdir(out):
            if n.startswith(".") or n not in (f"kill.{fmt}", f"old.{fmt}", f"new.{fmt}", "ignored.png"):
                os.remove(os.path.join(out, n))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
