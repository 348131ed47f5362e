#!/usr/bin/env python3
"""A stand-in FDM server: a Winkler bed, one spring k (and dashpot c) per coupling point.

Written from docs/protocol.md with the Python standard library only, to prove the FDM side
of the coupling can be swapped for a solver nobody here wrote against our DEM client. The
bed: n points at x0 + i h, y = 0 (x0 = -h (n - 1) / 2), each of mass m per metre, held to its
rest position by k (N/m per metre) and c (N s/m per metre) in x and y; each step
    a = (F - k (x - x_rest) - c v) / m;  v += dt a;  x += dt v
(the same operations in the same order as coupling::toy::WinklerBed, so the numbers agree
bit for bit). Usage:

  winkler_server.py --listen 127.0.0.1:0 --token T --dt 2e-5 --steps 15000 --n 13
                    --spacing 0.1 --k 1e6 --mass 1 --damping 1e4 --thickness 1.3 --out res.txt

Prints "LISTENING host:port" on stdout once it listens. The result file holds one line per
point, "i x_bits y_bits vx_bits vy_bits fx_bits fy_bits" (the 64 bits of each float as an
integer), after a first line "end_step N". Exit status 0 on a finished run, 1 otherwise, with
the reason on stderr.
"""

import argparse
import socket
import sys
import time

import dfcp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--listen", default="127.0.0.1:0")
    ap.add_argument("--token", required=True)
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--n", type=int, default=13)
    ap.add_argument("--spacing", type=float, default=0.1)
    ap.add_argument("--k", type=float, required=True)
    ap.add_argument("--mass", type=float, required=True)
    ap.add_argument("--damping", type=float, default=0.0)
    ap.add_argument("--thickness", type=float, required=True)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.n < 2 or a.k <= 0 or a.mass <= 0 or a.dt <= 0 or a.damping < 0:
        sys.exit("winkler_server: need n >= 2, k > 0, mass > 0, dt > 0, damping >= 0")

    n, h, k, m, c, dt = a.n, a.spacing, a.k, a.mass, a.damping, a.dt
    x0 = -0.5 * h * (n - 1.0)
    rest = [(x0 + h * i, 0.0) for i in range(n)]
    x = [list(p) for p in rest]
    v = [[0.0, 0.0] for _ in range(n)]
    f = [[0.0, 0.0] for _ in range(n)]

    host, port = a.listen.rsplit(":", 1)
    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.bind((host, int(port)))
    srv.listen(4)
    srv.settimeout(a.timeout)
    print("LISTENING %s:%d" % srv.getsockname(), flush=True)

    deadline = time.monotonic() + a.timeout
    while True:  # accept until a client presents the token
        srv.settimeout(max(0.01, deadline - time.monotonic()))
        sock, _ = srv.accept()
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(a.timeout)
        try:
            peer = dfcp.expect(sock, "Hello")
        except (dfcp.ProtocolError, dfcp.PeerAborted, socket.timeout) as e:
            sock.close()
            print("refused a connection: %s" % e, file=sys.stderr)
            continue
        why = dfcp.check_hello(peer, dfcp.DEM_CLIENT, dt, a.thickness, a.token, 0)
        if why is not None:
            sock.sendall(dfcp.abort(0, "handshake refused: " + why))
            sock.close()
            if why == "run token mismatch":
                continue
            sys.exit("winkler_server: handshake refused: " + why)
        break

    sock.sendall(dfcp.hello(dfcp.FDM_SERVER, 0, dt, a.thickness, "python winkler stand-in", a.token))
    sock.sendall(dfcp.interface([1000 + i for i in range(n)], rest, [(i, i + 1) for i in range(n - 1)]))
    step = 0
    try:
        while step < a.steps:
            sock.sendall(dfcp.step_state(step, step * dt, x, v))
            msg = dfcp.recv(sock)
            if msg["kind"] != "StepForces" or msg["step"] != step or len(msg["forces"]) != n:
                raise dfcp.ProtocolError("step %d: expected StepForces for step %d with %d points, got %s"
                                         % (step, step, n, msg["kind"]))
            for i in range(n):
                f[i][0], f[i][1] = msg["forces"][i]
            for i in range(n):
                r = rest[i]
                for d in (0, 1):
                    acc = (f[i][d] - k * (x[i][d] - r[d]) - c * v[i][d]) / m
                    v[i][d] += dt * acc
                    x[i][d] += dt * v[i][d]
            step += 1
        sock.sendall(dfcp.finish(step))
        fin = dfcp.expect(sock, "Finish")
        if fin["step"] != step:
            raise dfcp.ProtocolError("client finished at step %d, server at %d" % (fin["step"], step))
    except dfcp.PeerAborted as e:
        sys.exit("winkler_server: step %d: %s" % (step, e))
    except (dfcp.ProtocolError, socket.timeout, OSError) as e:
        try:
            sock.sendall(dfcp.abort(step, str(e)))
        except OSError:
            pass
        sys.exit("winkler_server: step %d: %s" % (step, e))
    finally:
        sock.close()

    with open(a.out, "w") as out:
        out.write("end_step %d\n" % step)
        for i in range(n):
            vals = [x[i][0], x[i][1], v[i][0], v[i][1], f[i][0], f[i][1]]
            out.write("%d %s\n" % (i, " ".join(str(dfcp.bits(q)) for q in vals)))


if __name__ == "__main__":
    main()
