"""The tiny program that answers requests for a submission inside the sandbox (standard library only).

The grader copies this file into the sandbox as ``/pbm/runner.py`` and starts it once per submission (again
after any failure that killed it)::

    python3 -I -S runner.py python solution.py CONFIG     # a Python submission: run(request) per request
    python3 -I -S runner.py exec /pbm/solution CONFIG     # any executable: one process per request
    python3 -I -S runner.py build /build /src CAP REAP    # a C++ submission's make, once

``CONFIG`` is a JSON object: ``memory_mb``, ``processes``, ``file_mb`` (for messages), ``stdout_bytes`` (the
executable's output cap), ``reap`` (true inside a PID namespace of its own: after each request every
other process in it is killed, so nothing a request started outlives it), ``src`` (the grader's read-only
copy of the submission: a Python submission's is copied into its working folder, empty at every start,
before it is imported).

A build (its arguments: the build folder, the sources, ``CAP`` the largest program it may hand back in
bytes, ``REAP`` 1 inside a PID namespace) copies ``/src`` into ``/build/src`` (a tmpfs of its own), runs
``make`` there (its output on stderr), kills whatever the build left running, and opens ``bin/solution``
without following a link at any step (``/build`` → ``src`` → ``bin`` → ``solution``, each ``O_NOFOLLOW``), checks that it is an executable
regular file on the build's own tmpfs, and writes one JSON line ``{"make": rc, "size": n}`` followed by its
``n`` bytes on stdout (``{"make": rc, "why": "..."}`` when there is none).  Whatever it writes there, it is
something the submission's own sandbox could make: none of the grader's or another student's files is
in it.

The protocol is one JSON line each way, on the runner's own stdin and stdout (:class:`pbm.child.JsonLineChild`
on the grader's side).  First the runner says ``{"ready": true}`` — or ``{"fatal": "..."}`` when the module
cannot be imported — then it answers each ``{"i": k, "request": {...}}`` with ``{"i": k, "response": {...}}``
or ``{"i": k, "error": "..."}``; for an executable, ``{"i": k, "returncode": rc, "stdout": BASE64}``
(``"overflow": "stdout"`` when it printed more than its cap).  The grader times each request itself (a
submission can write on this channel: nothing in it is trusted).  What
the submission prints goes to stderr, never onto the protocol channel, and it reads ``/dev/null`` as its
stdin.  Limits are not enforced here: the grader enforces wall clock, CPU and output from outside.
"""

import os
import signal
import stat
import sys

# errno, json, time, traceback: imported by main() for requests; a build needs none of them (it starts faster)


def _where(tb, module_file):
    """' (solution.py, line 42, in run_particle)' for the innermost frame in the submission."""
    frames = [f for f in traceback.extract_tb(tb) if os.path.basename(f.filename) == module_file]
    if not frames:
        return ""
    f = frames[-1]
    return f" ({module_file}, line {f.lineno}, in {f.name})"


def _describe(exc, config, module_file):
    where = _where(exc.__traceback__, module_file)
    if isinstance(exc, MemoryError):
        return f"ran out of memory (MemoryError at the sandbox's limit of {config['memory_mb']} MiB)" + where
    msg = str(exc).strip().splitlines()[0][:300] if str(exc).strip() else ""
    text = f"{type(exc).__name__}: {msg}".rstrip(": ")
    if isinstance(exc, ModuleNotFoundError) and exc.name and exc.name.split(".")[0] not in sys.stdlib_module_names:
        return (f"{text}{where}: submissions run on Python's standard library only (no numpy or other"
                " installed packages); write the model with math and lists, or ship your own module beside"
                " solution.py")
    hint = {errno.EAGAIN: f"hit the sandbox's process limit ({config['processes']} processes)",
            errno.EFBIG: f"hit the sandbox's file size limit ({config['file_mb']} MiB)",
            errno.ENOSPC: "filled the sandbox's private disk space",
            errno.ENETUNREACH: "the sandbox has no network",
            errno.ECONNREFUSED: "the sandbox has no network (only a loopback of its own)",
            errno.EACCES: "the sandbox may not touch that file",
            errno.EROFS: "the sandbox may not touch that file"}.get(getattr(exc, "errno", None))
    return (f"{hint}: {text}" if hint and isinstance(exc, OSError) else text) + where


class Channel:
    """The protocol channel: the runner's original stdin and stdout, out of the submission's way."""

    def __init__(self):
        self.out = os.fdopen(os.dup(1), "w", encoding="utf-8")
        self.inp = os.fdopen(os.dup(0), "rb")
        os.dup2(2, 1)  # the submission's prints go to stderr
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)  # and it reads nothing
        os.close(null)
        self.pid = os.getpid()

    def send(self, obj):
        if os.getpid() != self.pid:  # a fork of the submission must not speak for it
            os._exit(0)
        self.out.write(json.dumps(obj, allow_nan=True) + "\n")
        self.out.flush()

    def send_text(self, text):
        self.out.write(text + "\n")
        self.out.flush()

    def requests(self):
        for line in self.inp:
            if line.strip():
                yield json.loads(line)


def reap_others(config):
    """Kill every other process of this sandbox (its PID namespace) and collect the dead children."""
    if config.get("reap"):
        try:
            os.kill(-1, signal.SIGKILL)  # all but this process and the namespace's init
        except OSError:
            pass
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def copy_tree(src, dst):
    """Copy the grader's copy ``src`` (folders, files, links: never followed) into ``dst``."""
    todo = [(os.fsencode(src), os.fsencode(dst))]
    while todo:
        s, d = todo.pop()
        for entry in os.scandir(s):
            target = os.path.join(d, entry.name)
            if entry.is_symlink():
                os.symlink(os.readlink(entry.path), target)
            elif entry.is_dir(follow_symlinks=False):
                os.mkdir(target, 0o755)
                todo.append((entry.path, target))
            else:
                with open(entry.path, "rb") as fin, open(target, "wb") as fout:
                    while True:
                        chunk = fin.read(1 << 20)
                        if not chunk:
                            break
                        fout.write(chunk)
                os.chmod(target, entry.stat(follow_symlinks=False).st_mode & 0o755)


def serve_python(module_path, config, chan):
    if config.get("src"):
        try:
            copy_tree(config["src"], os.getcwd())  # the sandbox gives every start an empty working folder
        except OSError as exc:
            chan.send({"fatal": f"the sandbox could not copy the submission's files into /work: {exc.strerror}"})
            return
    module_path = os.path.join(os.getcwd(), module_path)
    module_file = os.path.basename(module_path)
    sys.path.insert(0, os.path.dirname(module_path))
    sys.dont_write_bytecode = True
    try:
        import importlib.util

        spec = importlib.util.spec_from_file_location("submission", module_path)
        module = importlib.util.module_from_spec(spec)
        sys.modules["submission"] = module
        spec.loader.exec_module(module)
        run = getattr(module, "run", None)
        if not callable(run):
            chan.send({"fatal": f"{module_file} defines no function run(request)"})
            return
    except BaseException as exc:  # noqa: BLE001 - any failure to import is reported, not raised
        if os.getpid() != chan.pid:
            os._exit(0)
        chan.send({"fatal": f"importing {module_file} failed: {_describe(exc, config, module_file)}"})
        return
    reap_others(config)
    chan.send({"ready": True})
    for msg in chan.requests():
        i = msg["i"]
        try:
            response = run(msg["request"])
            if os.getpid() != chan.pid:
                os._exit(0)
            try:
                text = json.dumps(response, allow_nan=True)
            except (TypeError, ValueError) as exc:
                chan.send({"i": i, "error": f"run() returned something that is not JSON data: {exc}"})
                continue
            chan.send_text(f'{{"i": {i}, "response": {text}}}')
        except NotImplementedError as exc:
            chan.send({"i": i, "response": {"error": f"not implemented{': ' + str(exc) if str(exc) else ''}"}})
        except BaseException as exc:  # noqa: BLE001 - the submission's failure is the answer
            if os.getpid() != chan.pid:
                os._exit(0)
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                chan.send({"i": i, "error": f"run() raised {type(exc).__name__} (it must return a dict)"})
            else:
                chan.send({"i": i, "error": _describe(exc, config, module_file)})
        finally:
            reap_others(config)


def _empty(folder):
    for entry in os.scandir(folder):
        try:
            if entry.is_dir(follow_symlinks=False):
                import shutil

                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                os.unlink(entry.path)
        except OSError:
            pass


def run_once(exe, request_bytes, cap, config):
    """Start ``exe`` with the request on its stdin; (return code, stdout, overflowed)."""
    import selectors
    import subprocess

    proc = subprocess.Popen([exe], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=2, close_fds=True,
                            start_new_session=True)
    sel = selectors.DefaultSelector()
    os.set_blocking(proc.stdin.fileno(), False)
    sel.register(proc.stdout, selectors.EVENT_READ, "out")
    sel.register(proc.stdin, selectors.EVENT_WRITE, "in")
    view, out, overflow, exited_at, reading = memoryview(request_bytes), bytearray(), False, None, True
    while reading:
        if exited_at is None and proc.poll() is not None:
            exited_at = time.monotonic()
        if exited_at is not None and time.monotonic() - exited_at > 0.05:
            break  # it exited 50 ms ago: what still holds its stdout is a leftover
        for key, _ in sel.select(0.05):
            if key.data == "in":
                try:
                    n = os.write(key.fileobj.fileno(), view[:65536])
                except BlockingIOError:
                    continue
                except OSError:
                    n = len(view)
                view = view[n:]
                if not view:
                    sel.unregister(key.fileobj)
                    key.fileobj.close()
                continue
            chunk = os.read(key.fileobj.fileno(), 65536)
            if not chunk:  # its stdout is closed: it is exiting (the grader's wall clock bounds the wait)
                reading = False
                break
            out += chunk
            if len(out) > cap:
                overflow = True
                break
        if overflow:
            break
    if not overflow:
        proc.wait()  # let it finish exiting rather than kill it mid-exit
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # whatever it left behind in its session
    except OSError:
        pass
    sel.close()
    for stream in (proc.stdin, proc.stdout):
        if not stream.closed:
            stream.close()
    rc = proc.wait()
    reap_others(config)
    return rc, bytes(out[:cap]), overflow


def serve_exec(exe, config, chan):
    import base64

    cap = int(config.get("stdout_bytes", 8 << 20))
    cwd = os.getcwd()
    chan.send({"ready": True})
    for msg in chan.requests():
        i = msg["i"]
        _empty(cwd)  # every request starts in an empty folder
        try:
            rc, out, overflow = run_once(exe, json.dumps(msg["request"]).encode(), cap, config)
        except OSError as exc:
            chan.send({"i": i, "error": f"could not start the program: {exc.strerror or exc}"})
            continue
        reply = {"i": i, "returncode": rc, "stdout": base64.b64encode(out).decode("ascii")}
        if overflow:
            reply["overflow"] = "stdout"
        chan.send(reply)


def _built(build, cap):
    """(the bytes of build/src/bin/solution, None) or (None, why not): opened without following a link."""
    names = {"src": "the build folder", "bin": "bin"}
    fd = os.open(build, os.O_RDONLY | os.O_DIRECTORY)
    try:
        dev = os.fstat(fd).st_dev
        for part in ("src", "bin"):
            try:
                nxt = os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fd)
            except OSError as exc:
                return None, f"{names[part]} is not a folder the build made ({exc.strerror}: a link is not followed)"
            os.close(fd)
            fd = nxt
        try:
            f = os.open("solution", os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK, dir_fd=fd)
        except OSError as exc:
            return None, f"bin/solution cannot be opened as a file ({exc.strerror}: a link is not followed)"
    finally:
        os.close(fd)
    try:
        st = os.fstat(f)
        if not stat.S_ISREG(st.st_mode):
            return None, "bin/solution is not a regular file"
        if st.st_dev != dev:
            return None, "bin/solution is not a file the build wrote"
        if not st.st_mode & 0o111:
            return None, "bin/solution is not executable"
        if st.st_size > cap:
            return None, f"bin/solution is larger than {cap >> 20} MiB"
        data = b""
        while len(data) <= cap:
            chunk = os.read(f, 1 << 20)
            if not chunk:
                return data, None
            data += chunk
        return None, f"bin/solution is larger than {cap >> 20} MiB"
    finally:
        os.close(f)


def _head(rc, size=None, why=None):
    """The build's first line (JSON, written by hand: the json module is not loaded for a build)."""
    if size is not None:
        return f'{{"make": {rc}, "size": {size}}}'.encode()
    text = "".join(c if c.isprintable() and c not in '"\\' else " " for c in why)
    return f'{{"make": {"null" if rc is None else rc}, "why": "{text}"}}'.encode()


def serve_build(build, src_copy, cap, reap):
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # make's output is the build log, on stderr
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    src = os.path.join(build, "src")
    try:
        os.mkdir(src, 0o755)
        copy_tree(src_copy, src)
    except OSError as exc:
        out.write(_head(None, why=f"could not copy the sources into /build: {exc.strerror}"))
        out.flush()
        return
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            os.chdir(src)
            os.execvp("make", ["make"])
        finally:
            os._exit(127)
    rc = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    reap_others({"reap": reap})  # nothing the build started may touch what is read next
    data, why = (None, "could not start make" if rc == 127 else "make failed") if rc else _built(build, cap)
    out.write(_head(rc, size=len(data)) + b"\n" + data if data is not None else _head(rc, why=why))
    out.flush()


def main():
    if sys.argv[1] == "build":
        serve_build(sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5] == "1")
        return
    global errno, json, time, traceback
    import errno
    import json
    import time
    import traceback

    mode, target, config = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    chan = Channel()
    if mode == "python":
        serve_python(target, config, chan)
    else:
        serve_exec(target, config, chan)


if __name__ == "__main__":
    main()
