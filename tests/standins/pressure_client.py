#!/usr/bin/env python3
"""A stand-in DEM client that returns a uniform pressure on the coupling points.

Written from docs/protocol.md with the Python standard library only, to prove the DEM side
of the coupling can be swapped against our FDM server. Every step it takes the coordinates
x_n it receives and answers with the nodal forces of a uniform pressure p (Pa, pushing into
the FDM body) on every interface segment: a segment a -> b of length L with left (outward)
normal n gets the force -p L n per metre out of plane, (p dy, -p dx), half to each end
(the lever rule at the segment midpoint; the same operations in the same order as
coupling::mapping::uniform_pressure_forces). It answers checkpoint requests (it has no state
to save) and ends at the server's Finish. Usage:

  pressure_client.py --server 127.0.0.1:PORT --token T --dt 2e-5 --thickness 1.3 --pressure 5e4

Exit status 0 after Finish, 1 otherwise with the reason on stderr.
"""

import argparse
import socket
import sys

import dfcp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--token", required=True)
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--thickness", type=float, required=True)
    ap.add_argument("--pressure", type=float, required=True)
    ap.add_argument("--step", type=int, default=0, help="step of a restored run")
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    p = a.pressure
    host, port = a.server.rsplit(":", 1)
    sock = dfcp.connect(host, int(port), a.timeout, a.timeout)
    step = a.step
    try:
        sock.sendall(dfcp.hello(dfcp.DEM_CLIENT, step, a.dt, a.thickness, "python pressure stand-in", a.token))
        srv = dfcp.expect(sock, "Hello")
        why = dfcp.check_hello(srv, dfcp.FDM_SERVER, a.dt, a.thickness, a.token, step)
        if why is not None:
            sock.sendall(dfcp.abort(step, "handshake refused: " + why))
            sys.exit("pressure_client: handshake refused: " + why)
        desc = dfcp.expect(sock, "InterfaceDescription")
        segs = desc["segments"]
        n = len(desc["ids"])
        while True:
            msg = dfcp.recv(sock)
            kind = msg["kind"]
            if kind == "StepState":
                if msg["step"] != step or len(msg["coords"]) != n:
                    raise dfcp.ProtocolError("step %d: StepState for step %d with %d points"
                                             % (step, msg["step"], len(msg["coords"])))
                x = msg["coords"]
                out = [[0.0, 0.0] for _ in range(n)]
                for ia, ib in segs:
                    dx = x[ib][0] - x[ia][0]
                    dy = x[ib][1] - x[ia][1]
                    fx = 0.5 * (p * dy)
                    fy = 0.5 * (-p * dx)
                    out[ia][0] += fx
                    out[ia][1] += fy
                    out[ib][0] += fx
                    out[ib][1] += fy
                sock.sendall(dfcp.step_forces(step, out))
                step += 1
            elif kind == "CheckpointRequest":
                sock.sendall(dfcp.checkpoint_ack(msg["step"], msg["tag"]))
            elif kind == "Finish":
                sock.sendall(dfcp.finish(step))
                return
            else:
                raise dfcp.ProtocolError("step %d: unexpected %s" % (step, kind))
    except dfcp.PeerAborted as e:
        sys.exit("pressure_client: step %d: %s" % (step, e))
    except (dfcp.ProtocolError, socket.timeout, OSError) as e:
        try:
            sock.sendall(dfcp.abort(step, str(e)))
        except OSError:
            pass
        sys.exit("pressure_client: step %d: %s" % (step, e))
    finally:
        sock.close()


if __name__ == "__main__":
    main()
