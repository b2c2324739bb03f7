"""The GIL is released while tetcast renders, and two threads render at once.

Shown by an invariant, not by timing: each render reads its camera from a
named pipe (a FIFO), so it cannot finish before Python code on the main
thread writes the camera into it. The main thread first waits until both
renders are inside the native call with their pipes open for reading (a
non-blocking open for writing succeeds only then), and only then writes
both cameras. If a render held the GIL, the main thread could not run and
the scenario would never end: it runs in a subprocess with a generous
timeout, so that failure is a failed test, not a hung suite.
"""

import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import errno, json, os, sys, threading
    import numpy as np
    import tetcast

    tmp = sys.argv[1]
    mesh = tetcast.read("demo")
    cam = {"eye": [3.0, -4.0, 2.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0],
           "projection": "perspective", "fov_y_deg": 40.0}
    want = mesh.render(cam, size=(64, 48))
    fifos = [os.path.join(tmp, f"cam{i}.json") for i in range(2)]
    for f in fifos:
        os.mkfifo(f)
    images = [None, None]
    renderers = [mesh.renderer(size=(64, 48)) for _ in fifos]

    def work(i):
        images[i] = renderers[i].render(fifos[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    # Wait until every render has its pipe open for reading: both are then
    # inside the native call at once, and this thread still runs.
    fds = [None, None]
    spins = 0
    while None in fds:
        for i, f in enumerate(fifos):
            if fds[i] is None:
                try:
                    fds[i] = os.open(f, os.O_WRONLY | os.O_NONBLOCK)
                except OSError as e:
                    if e.errno != errno.ENXIO:
                        raise
        spins += 1
    assert all(t.is_alive() for t in threads), "a render ended before its camera was written"
    for fd in fds:
        os.set_blocking(fd, True)
        os.write(fd, json.dumps(cam).encode())
        os.close(fd)
    for t in threads:
        t.join()
    for im in images:
        assert im is not None and np.array_equal(im.view(np.uint32), want.view(np.uint32))
    print("both rendered", spins)
    """
)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_two_threads_render_at_once_with_the_gil_released(tmp_path):
    r = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    assert "both rendered" in r.stdout
