//! Faults and bad input, each one tested: handshake refusals, strangers, peer death,
//! silence, NaN on the wire and NaN at home, out-of-step messages. Every error names the step
//! and the cause; nothing panics or hangs (every wait is bounded by a short timeout).

mod common;
use common::*;
use coupling::toy::{RigidBlock, WinklerBed};
use coupling::*;
use proto::{Hello, Message, Role, StepForces, PROTOCOL_VERSION};
use std::io::{Read, Write};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

const DT: f64 = 2e-5;

fn opts(timeout_ms: u64) -> TcpOptions {
    TcpOptions {
        timeout: Duration::from_millis(timeout_ms),
        connect_timeout: Duration::from_millis(timeout_ms),
        ..TcpOptions::default()
    }
}

fn dem_hello(role: Role, token: &str, dt: f64) -> Message {
    Message::Hello(Hello {
        role,
        protocol_version: PROTOCOL_VERSION,
        step: 0,
        dt,
        slice_thickness: THICKNESS,
        solver_name: "raw test peer".into(),
        units: "SI".into(),
        token: token.into(),
    })
}

/// Runs our FDM server (toy bed) on an ephemeral port while `peer` plays the client.
fn with_server<R>(
    o: TcpOptions,
    end: u64,
    peer: impl FnOnce(SocketAddr) -> R + Send,
) -> (Result<RunSummary, CouplingError>, R, Duration)
where
    R: Send,
{
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), o).unwrap();
    let addr = server.local_addr().unwrap();
    let (cf, _) = cfgs(DT);
    let (mut bed, _) = damped(DT);
    std::thread::scope(|s| {
        let h = s.spawn(|| {
            let t0 = Instant::now();
            let r = serve_fdm_tcp(&server, &mut bed, &cf, &sched(end));
            (r, t0.elapsed())
        });
        let p = peer(addr);
        let (r, el) = h.join().unwrap();
        (r, p, el)
    })
}

/// A raw client: handshake, then `n` correct step answers, then returns the transport.
fn raw_client_steps(addr: SocketAddr, n: u64) -> TcpTransport {
    let mut t = TcpTransport::connect(addr, &opts(5_000)).unwrap();
    t.send(&dem_hello(Role::DemClient, TOKEN, DT)).unwrap();
    assert!(matches!(t.recv().unwrap(), Message::Hello(_)));
    let Message::InterfaceDescription(d) = t.recv().unwrap() else {
        panic!("no interface")
    };
    for k in 0..n {
        let Message::StepState(s) = t.recv().unwrap() else {
            panic!("no state")
        };
        assert_eq!(s.step, k);
        t.send(&Message::StepForces(StepForces {
            step: k,
            forces: vec![[0.0, -1.0]; d.ids.len()],
        }))
        .unwrap();
    }
    t
}

#[test]
fn dt_mismatch_refused_on_both_sides() {
    let (mut bed, mut block) = damped(DT);
    let (cf, _) = cfgs(DT);
    let cd = SideConfig::new("block-toy", 1e-5, THICKNESS, TOKEN);
    let (a, b) = run_in_process(
        &mut bed,
        &mut block,
        &cf,
        &cd,
        &sched(10),
        Duration::from_secs(5),
    );
    let fe = a.unwrap_err();
    assert!(matches!(
        fe,
        CouplingError::Handshake {
            source: proto::handshake::HandshakeError::DtMismatch { .. },
            ..
        }
    ));
    let de = b.unwrap_err().to_string();
    assert!(
        de.contains("time step mismatch") && de.contains("1e-5"),
        "{de}"
    );
}

#[test]
fn thickness_mismatch_refused() {
    let (mut bed, mut block) = damped(DT);
    let (cf, _) = cfgs(DT);
    let cd = SideConfig::new("block-toy", DT, 1.0, TOKEN);
    let (a, b) = run_in_process(
        &mut bed,
        &mut block,
        &cf,
        &cd,
        &sched(10),
        Duration::from_secs(5),
    );
    assert!(a
        .unwrap_err()
        .to_string()
        .contains("slice thickness mismatch"));
    assert!(b
        .unwrap_err()
        .to_string()
        .contains("slice thickness mismatch"));
}

#[test]
fn wrong_role_refused() {
    let (r, reply, _) = with_server(opts(3_000), 10, |addr| {
        let mut t = TcpTransport::connect(addr, &opts(3_000)).unwrap();
        t.send(&dem_hello(Role::FdmServer, TOKEN, DT)).unwrap();
        t.recv().unwrap()
    });
    let e = r.unwrap_err().to_string();
    assert!(e.contains("wrong role"), "{e}");
    let Message::Abort { reason, .. } = reply else {
        panic!("expected Abort, got {reply:?}")
    };
    assert!(reason.contains("wrong role"), "{reason}");
}

#[test]
fn client_refuses_a_server_with_another_dt() {
    // our DEM client against a raw server that answers with dt = 1e-6
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts(3_000)).unwrap();
    let addr = server.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let mut t = server
            .accept_until(Instant::now() + Duration::from_secs(3))
            .unwrap();
        let _ = t.recv().unwrap();
        t.send(&Message::Hello(Hello {
            role: Role::FdmServer,
            protocol_version: 1,
            step: 0,
            dt: 1e-6,
            slice_thickness: THICKNESS,
            solver_name: "raw".into(),
            units: "SI".into(),
            token: TOKEN.into(),
        }))
        .unwrap();
        t.recv().unwrap()
    });
    let (_, cd) = cfgs(DT);
    let (_, mut block) = damped(DT);
    let e = connect_and_run_dem(addr, &opts(3_000), &mut block, &cd).unwrap_err();
    assert!(e.to_string().contains("time step mismatch"), "{e}");
    let m = h.join().unwrap();
    assert!(matches!(m, Message::Abort { .. }), "{m:?}");
}

/// A stranger with the wrong token is refused and the server keeps listening for the real
/// client; so is one speaking another protocol version, and one sending garbage.
#[test]
fn strangers_are_refused_and_the_run_goes_on() {
    let (r, (stranger, v2, garbage), _) = with_server(opts(5_000), 50, |addr| {
        let mut t = TcpTransport::connect(addr, &opts(3_000)).unwrap();
        t.send(&dem_hello(Role::DemClient, "not-the-token", DT))
            .unwrap();
        let stranger = t.recv();
        drop(t);
        // version 2 frame: refused at the header
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        let mut frame = Vec::new();
        proto::encode(&dem_hello(Role::DemClient, TOKEN, DT), &mut frame).unwrap();
        frame[4] = 2;
        s.write_all(&frame).unwrap();
        let mut reply = Vec::new();
        let _ = s.read_to_end(&mut reply);
        let v2 = proto::decode(&mut reply);
        drop(s);
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        s.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let mut reply = Vec::new();
        let _ = s.read_to_end(&mut reply);
        let garbage = proto::decode(&mut reply);
        drop(s);
        // the real client
        let (_, cd) = cfgs(DT);
        let (_, mut block) = damped(DT);
        connect_and_run_dem(addr, &opts(3_000), &mut block, &cd).unwrap();
        (stranger, v2, garbage)
    });
    assert_eq!(r.unwrap().end_step, 50);
    match stranger {
        Ok(Message::Abort { reason, .. }) => assert!(reason.contains("token"), "{reason}"),
        other => panic!("stranger got {other:?}"),
    }
    match v2 {
        Ok(Some(Message::Abort { reason, .. })) => {
            assert!(reason.contains("version 2"), "{reason}")
        }
        other => panic!("v2 peer got {other:?}"),
    }
    match garbage {
        Ok(Some(Message::Abort { reason, .. })) => assert!(reason.contains("magic"), "{reason}"),
        other => panic!("garbage peer got {other:?}"),
    }
}

/// No client with the token at all: the server gives up after the connect timeout.
#[test]
fn server_without_client_times_out() {
    let (r, _, el) = with_server(opts(300), 10, |_| ());
    let e = r.unwrap_err().to_string();
    assert!(e.contains("step 0") && e.contains("token"), "{e}");
    assert!(el < Duration::from_secs(3));
}

#[test]
fn client_killed_mid_run_names_the_step() {
    let (r, (), el) = with_server(opts(5_000), 100, |addr| {
        drop(raw_client_steps(addr, 7));
    });
    let e = r.unwrap_err();
    assert_eq!(e.step(), Some(7));
    let msg = e.to_string();
    assert!(msg.contains("step 7") && msg.contains("closed"), "{msg}");
    assert!(el < Duration::from_secs(5));
}

#[test]
fn silent_client_times_out_naming_the_step() {
    let (r, told, el) = with_server(opts(400), 100, |addr| {
        // answer 3 steps, then read StepState 3 and stay silent: the next frame we get is
        // the server's Abort after its 0.4 s timeout (our own timeout is 5 s)
        let mut t = raw_client_steps(addr, 3);
        assert!(matches!(t.recv().unwrap(), Message::StepState(_)));
        t.recv()
    });
    let e = r.unwrap_err();
    assert_eq!(e.step(), Some(3));
    assert!(
        e.to_string().contains("no frame from the peer within"),
        "{e}"
    );
    match told {
        Ok(Message::Abort { step: 3, reason }) => assert!(reason.contains("no frame"), "{reason}"),
        other => panic!("the silent client got {other:?}"),
    }
    assert!(el < Duration::from_secs(3), "took {el:?}");
}

#[test]
fn server_killed_mid_run_names_the_step() {
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts(3_000)).unwrap();
    let addr = server.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let (cf, _) = cfgs(DT);
        let (mut bed, _) = damped(DT);
        let mut p = accept_fdm(&server, &cf, FdmSide::interface(&bed), 0, &sched(100)).unwrap();
        // the FDM side "dies" after 5 steps: the participant is dropped without a word, as
        // the kernel closes the socket of a killed process
        for _ in 0..5 {
            let (x, v) = FdmSide::state(&bed);
            let f = p.exchange(FdmSide::time(&bed), x, v).unwrap().to_vec();
            bed.apply_forces(&f);
            bed.advance().unwrap();
        }
        drop(p);
    });
    let (_, cd) = cfgs(DT);
    let (_, mut block) = damped(DT);
    let e = connect_and_run_dem(addr, &opts(3_000), &mut block, &cd).unwrap_err();
    assert_eq!(e.step(), Some(5), "{e}");
    assert!(e.to_string().contains("closed"), "{e}");
    h.join().unwrap();
}

/// A NaN force on the wire (hand-made bytes: our encoder refuses to make them) is refused:
/// the server stops naming the step, the field and the index, and tells the peer why.
#[test]
fn nan_force_on_the_wire_is_refused() {
    // a raw std socket plays the client, so it can send bytes our encoder would refuse
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts(3_000)).unwrap();
    let addr = server.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let (cf, _) = cfgs(DT);
        let (mut bed, _) = damped(DT);
        serve_fdm_tcp(&server, &mut bed, &cf, &sched(100))
    });
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    let mut out = Vec::new();
    proto::encode(&dem_hello(Role::DemClient, TOKEN, DT), &mut out).unwrap();
    s.write_all(&out).unwrap();
    let mut inbuf = Vec::new();
    let next = |s: &mut std::net::TcpStream, inbuf: &mut Vec<u8>| loop {
        if let Some(m) = proto::decode(inbuf).unwrap() {
            return m;
        }
        let mut chunk = [0u8; 4096];
        let n = s.read(&mut chunk).unwrap();
        assert!(n > 0, "server closed early");
        inbuf.extend_from_slice(&chunk[..n]);
    };
    assert!(matches!(next(&mut s, &mut inbuf), Message::Hello(_)));
    let Message::InterfaceDescription(d) = next(&mut s, &mut inbuf) else {
        panic!()
    };
    let Message::StepState(st) = next(&mut s, &mut inbuf) else {
        panic!()
    };
    assert_eq!(st.step, 0);
    let mut frame = Vec::new();
    proto::encode(
        &Message::StepForces(StepForces {
            step: 0,
            forces: vec![[0.0, -1.0]; d.ids.len()],
        }),
        &mut frame,
    )
    .unwrap();
    let at = 16 + 12 + 16 * 4 + 8;
    frame[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    s.write_all(&frame).unwrap();
    let reply = next(&mut s, &mut inbuf);
    let e = h.join().unwrap().unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.step(), Some(0));
    assert!(
        msg.contains("forces`[9]") && msg.contains("not finite"),
        "{msg}"
    );
    let Message::Abort { reason, step } = reply else {
        panic!("{reply:?}")
    };
    assert_eq!(step, 0);
    assert!(reason.contains("not finite"), "{reason}");
}

/// A DEM side whose forces turn NaN: our client refuses to send them, and the server is told.
#[test]
fn nan_at_home_is_not_sent() {
    struct NanDem(RigidBlock);
    impl DemSide for NanDem {
        fn step(&self) -> u64 {
            self.0.step()
        }
        fn set_up_interface(&mut self, d: &proto::InterfaceDescription) -> Result<(), SideError> {
            self.0.set_up_interface(d)
        }
        fn set_interface(&mut self, c: &[[f64; 2]], v: &[[f64; 2]]) {
            self.0.set_interface(c, v)
        }
        fn advance(&mut self) -> Result<(), SideError> {
            self.0.advance()
        }
        fn interface_contacts(&self) -> Vec<SegmentContact> {
            let mut c = self.0.interface_contacts();
            if self.0.step() == 12 && !c.is_empty() {
                c[0].force[1] = f64::NAN;
            }
            c
        }
        fn checkpoint(&mut self, t: &str) -> Result<(), SideError> {
            self.0.checkpoint(t)
        }
        fn restore(&mut self, t: &str) -> Result<(), SideError> {
            self.0.restore(t)
        }
    }
    let (mut bed, block) = damped(DT);
    let mut dem = NanDem(block);
    let (cf, cd) = cfgs(DT);
    let (a, b) = run_in_process(
        &mut bed,
        &mut dem,
        &cf,
        &cd,
        &sched(100),
        Duration::from_secs(5),
    );
    let de = b.unwrap_err();
    assert!(
        matches!(de, CouplingError::NonFinite { step: 11, .. }),
        "{de}"
    );
    let fe = a.unwrap_err();
    assert!(
        matches!(fe, CouplingError::PeerAborted { step: 11, .. }),
        "{fe}"
    );
    assert!(
        fe.to_string()
            .contains("DEM interface forces is not finite"),
        "{fe}"
    );
}

#[test]
fn out_of_step_and_wrong_size_answers_are_refused() {
    let (r, _, _) = with_server(opts(3_000), 100, |addr| {
        let mut t = raw_client_steps(addr, 4);
        let _ = t.recv().unwrap();
        t.send(&Message::StepForces(StepForces {
            step: 5,
            forces: vec![[0.0, 0.0]; N_BED],
        }))
        .unwrap();
        t.recv().ok()
    });
    let e = r.unwrap_err().to_string();
    assert!(e.contains("step 4") && e.contains("for step 5"), "{e}");

    let (r, _, _) = with_server(opts(3_000), 100, |addr| {
        let mut t = raw_client_steps(addr, 1);
        let _ = t.recv().unwrap();
        t.send(&Message::StepForces(StepForces {
            step: 1,
            forces: vec![[0.0, 0.0]; 3],
        }))
        .unwrap();
        t.recv().ok()
    });
    let e = r.unwrap_err().to_string();
    assert!(e.contains("3 points") && e.contains("13"), "{e}");
}

/// A DEM solver failure is reported on both sides with the step.
#[test]
fn solver_failure_aborts_the_peer() {
    let (mut bed, mut block) = damped(DT);
    block.g = f64::INFINITY; // the block's state turns non-finite in its first advance
    let (cf, cd) = cfgs(DT);
    let (a, b) = run_in_process(
        &mut bed,
        &mut block,
        &cf,
        &cd,
        &sched(100),
        Duration::from_secs(5),
    );
    let de = b.unwrap_err().to_string();
    assert!(
        de.contains("step 0") && de.contains("DEM client solver failed"),
        "{de}"
    );
    let fe = a.unwrap_err().to_string();
    assert!(fe.contains("aborted") && fe.contains("not finite"), "{fe}");
}

/// An FDM side whose state turns NaN stops before sending it, naming the step and point.
#[test]
fn fdm_nan_state_is_not_sent() {
    let (mut bed, mut block) = damped(DT);
    bed.k = f64::NAN; // the first advance makes every coordinate NaN
    let (cf, cd) = cfgs(DT);
    let (a, b) = run_in_process(
        &mut bed,
        &mut block,
        &cf,
        &cd,
        &sched(100),
        Duration::from_secs(5),
    );
    let fe = a.unwrap_err();
    assert!(
        matches!(
            fe,
            CouplingError::NonFinite {
                step: 1,
                point: 0,
                ..
            }
        ),
        "{fe}"
    );
    let de = b.unwrap_err().to_string();
    assert!(
        de.contains("step 1") && de.contains("FDM coupling-point coordinates"),
        "{de}"
    );
}

/// A silent stranger holding the port does not stop the run: after its hello times out the
/// server takes the next connection.
#[test]
fn silent_stranger_does_not_block_the_run() {
    let o = TcpOptions {
        timeout: Duration::from_millis(500),
        connect_timeout: Duration::from_secs(5),
        ..TcpOptions::default()
    };
    let (r, (), _) = with_server(o, 20, |addr| {
        let s = std::net::TcpStream::connect(addr).unwrap();
        let (_, cd) = cfgs(DT);
        let (_, mut block) = damped(DT);
        let o = TcpOptions {
            timeout: Duration::from_secs(3),
            connect_timeout: Duration::from_secs(3),
            ..TcpOptions::default()
        };
        connect_and_run_dem(addr, &o, &mut block, &cd).unwrap();
        drop(s);
    });
    assert_eq!(r.unwrap().end_step, 20);
}

/// A peer whose hello quotes a huge string still gets a (shortened) Abort, not silence.
#[test]
fn refusal_of_a_huge_hello_is_still_sent() {
    let (r, reply, _) = with_server(opts(3_000), 10, |addr| {
        let mut t = TcpTransport::connect(addr, &opts(3_000)).unwrap();
        let Message::Hello(mut h) = dem_hello(Role::DemClient, TOKEN, DT) else {
            unreachable!()
        };
        h.units = "x".repeat(65_500); // the reason quoting it is above the 64 KiB string cap
        t.send(&Message::Hello(h)).unwrap();
        t.recv().unwrap()
    });
    assert!(r.unwrap_err().to_string().contains("units mismatch"));
    let Message::Abort { reason, .. } = reply else {
        panic!("expected Abort, got {reply:?}")
    };
    assert!(
        reason.contains("units mismatch") && reason.len() <= 4096,
        "{}",
        reason.len()
    );
}

#[test]
fn non_loopback_bind_refused_by_default() {
    let e = TcpServer::bind("0.0.0.0:0".parse().unwrap(), TcpOptions::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("loopback"), "{e}");
}

/// The in-memory transport sees the same faults: the peer dropping its end is "closed".
#[test]
fn in_memory_peer_drop_is_closed() {
    let (mut a, b) = mem_pair(Duration::from_millis(200));
    drop(b);
    let (cf, _) = cfgs(DT);
    let (mut bed, _): (WinklerBed, _) = damped(DT);
    let e = run_fdm(&mut bed, &mut a, &cf, &sched(5)).unwrap_err();
    assert!(e.to_string().contains("closed"), "{e}");
    let (mut a, _b) = mem_pair(Duration::from_millis(200));
    let t0 = Instant::now();
    let e = run_fdm(&mut bed, &mut a, &cf, &sched(5)).unwrap_err();
    assert!(e.to_string().contains("no frame"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(2));
}
