//! Transports: how frames move between the two participants. The participant code is the same
//! over each; both carry encoded `proto` frames, so the in-memory channel exercises the same
//! codec, caps and finiteness checks as TCP, and the two give bit-identical runs.

use crate::TransportError;
use proto::{encode, Decoder, Message};
use std::net::SocketAddr;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Default receive timeout: long enough for a slow step of a large model on a loaded machine,
/// short enough that a dead peer is noticed in under a minute.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(30);
/// Payload cap until the peer's hello has been accepted: a hello is under 200 KiB even with
/// three maximal strings, so an unauthenticated peer cannot make us allocate more.
pub const PRE_AUTH_MAX_PAYLOAD: u32 = 256 << 10;

/// A bidirectional, ordered, reliable frame channel.
pub trait Transport {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError>;
    /// Blocks for the next message, at most the transport's timeout.
    fn recv(&mut self) -> Result<Message, TransportError>;
    /// Sets the payload cap for received frames (lowered before the handshake).
    fn set_max_payload(&mut self, max: u32);
}

impl<T: Transport + ?Sized> Transport for &mut T {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        (**self).send(msg)
    }
    fn recv(&mut self) -> Result<Message, TransportError> {
        (**self).recv()
    }
    fn set_max_payload(&mut self, max: u32) {
        (**self).set_max_payload(max)
    }
}

/// One end of an in-memory channel carrying encoded frames (for running both sides in one
/// process: the in-process half of `tcp_equals_in_process`).
pub struct MemTransport {
    tx: mpsc::Sender<Vec<u8>>,
    rx: mpsc::Receiver<Vec<u8>>,
    timeout: Duration,
    decoder: Decoder,
}

/// Two connected in-memory ends with the given receive timeout.
pub fn mem_pair(timeout: Duration) -> (MemTransport, MemTransport) {
    let (tx_a, rx_b) = mpsc::channel();
    let (tx_b, rx_a) = mpsc::channel();
    let mk = |tx, rx| MemTransport {
        tx,
        rx,
        timeout,
        decoder: Decoder::default(),
    };
    (mk(tx_a, rx_a), mk(tx_b, rx_b))
}

impl Transport for MemTransport {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        let mut frame = Vec::new();
        encode(msg, &mut frame)?;
        self.tx.send(frame).map_err(|_| TransportError::Closed)
    }
    fn recv(&mut self) -> Result<Message, TransportError> {
        let frame = self.rx.recv_timeout(self.timeout).map_err(|e| match e {
            mpsc::RecvTimeoutError::Timeout => TransportError::Timeout(self.timeout),
            mpsc::RecvTimeoutError::Disconnected => TransportError::Closed,
        })?;
        match self.decoder.decode_slice(&frame)? {
            Some((m, used)) if used == frame.len() => Ok(m),
            _ => Err(TransportError::Setup(
                "in-memory frame is not exactly one frame".into(),
            )),
        }
    }
    fn set_max_payload(&mut self, max: u32) {
        self.decoder.max_payload = max;
    }
}

/// TCP settings.
#[derive(Debug, Clone)]
pub struct TcpOptions {
    /// Receive timeout for every frame; also bounds each send.
    pub timeout: Duration,
    /// How long the client retries connecting (the server may still be starting) and the
    /// server waits for a client that presents the token.
    pub connect_timeout: Duration,
    /// Allow binding a non-loopback address (ARCHITECTURE.md: loopback unless told otherwise).
    pub allow_remote: bool,
}

impl Default for TcpOptions {
    fn default() -> Self {
        TcpOptions {
            timeout: DEFAULT_TIMEOUT,
            connect_timeout: DEFAULT_TIMEOUT,
            allow_remote: false,
        }
    }
}

fn runtime() -> Result<Arc<tokio::runtime::Runtime>, TransportError> {
    tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map(Arc::new)
        .map_err(TransportError::Io)
}

/// The FDM side's listening socket.
pub struct TcpServer {
    rt: Arc<tokio::runtime::Runtime>,
    listener: tokio::net::TcpListener,
    opts: TcpOptions,
}

impl TcpServer {
    /// Binds `addr` (port 0 for an ephemeral port). A non-loopback address is refused unless
    /// `opts.allow_remote`.
    pub fn bind(addr: SocketAddr, opts: TcpOptions) -> Result<TcpServer, TransportError> {
        if !addr.ip().is_loopback() && !opts.allow_remote {
            return Err(TransportError::Setup(format!(
                "refusing to listen on {addr}: not a loopback address; the coupling binds to \
                 127.0.0.1 unless remote peers are allowed explicitly"
            )));
        }
        let rt = runtime()?;
        let listener = rt
            .block_on(tokio::net::TcpListener::bind(addr))
            .map_err(|e| TransportError::Setup(format!("cannot listen on {addr}: {e}")))?;
        Ok(TcpServer { rt, listener, opts })
    }

    pub fn local_addr(&self) -> Result<SocketAddr, TransportError> {
        Ok(self.listener.local_addr()?)
    }

    pub fn options(&self) -> &TcpOptions {
        &self.opts
    }

    /// Waits until `deadline` for the next connection.
    pub fn accept_until(&self, deadline: Instant) -> Result<TcpTransport, TransportError> {
        let wait = deadline.saturating_duration_since(Instant::now());
        let r = self
            .rt
            .block_on(async { tokio::time::timeout(wait, self.listener.accept()).await });
        let (stream, _peer) =
            r.map_err(|_| TransportError::Timeout(self.opts.connect_timeout))??;
        TcpTransport::new(self.rt.clone(), stream, &self.opts)
    }
}

/// One end of a TCP connection.
pub struct TcpTransport {
    rt: Arc<tokio::runtime::Runtime>,
    stream: tokio::net::TcpStream,
    timeout: Duration,
    /// Payload cap: the participant lowers it before the handshake and sets
    /// `SideConfig::max_payload` after it.
    decoder: Decoder,
    wbuf: Vec<u8>,
    rbuf: Vec<u8>,
}

impl TcpTransport {
    fn new(
        rt: Arc<tokio::runtime::Runtime>,
        stream: tokio::net::TcpStream,
        opts: &TcpOptions,
    ) -> Result<TcpTransport, TransportError> {
        stream.set_nodelay(true)?;
        Ok(TcpTransport {
            rt,
            stream,
            timeout: opts.timeout,
            decoder: Decoder::default(),
            wbuf: Vec::with_capacity(1 << 14),
            rbuf: Vec::with_capacity(1 << 14),
        })
    }

    /// Connects to the FDM server, retrying refused connections until `opts.connect_timeout`
    /// (the launcher starts both sides at once).
    pub fn connect(addr: SocketAddr, opts: &TcpOptions) -> Result<TcpTransport, TransportError> {
        if !addr.ip().is_loopback() && !opts.allow_remote {
            return Err(TransportError::Setup(format!(
                "refusing to connect to {addr}: not a loopback address and remote peers are not allowed"
            )));
        }
        let rt = runtime()?;
        let deadline = Instant::now() + opts.connect_timeout;
        let stream = rt.block_on(async {
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                match tokio::time::timeout(left, tokio::net::TcpStream::connect(addr)).await {
                    Ok(Ok(s)) => return Ok(s),
                    Ok(Err(_)) if Instant::now() + Duration::from_millis(50) < deadline => {
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                    Ok(Err(e)) => {
                        return Err(TransportError::Setup(format!(
                            "cannot connect to {addr} within {:?}: {e}",
                            opts.connect_timeout
                        )))
                    }
                    Err(_) => return Err(TransportError::Timeout(opts.connect_timeout)),
                }
            }
        })?;
        TcpTransport::new(rt, stream, opts)
    }

    /// The peer's address (for logs).
    pub fn peer_addr(&self) -> Option<SocketAddr> {
        self.stream.peer_addr().ok()
    }
}

fn eof_is_closed(e: std::io::Error) -> TransportError {
    match e.kind() {
        std::io::ErrorKind::UnexpectedEof
        | std::io::ErrorKind::ConnectionReset
        | std::io::ErrorKind::ConnectionAborted
        | std::io::ErrorKind::BrokenPipe => TransportError::Closed,
        _ => TransportError::Io(e),
    }
}

impl Transport for TcpTransport {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        self.wbuf.clear();
        encode(msg, &mut self.wbuf)?;
        let (stream, buf, timeout) = (&mut self.stream, &self.wbuf, self.timeout);
        self.rt
            .block_on(async { tokio::time::timeout(timeout, stream.write_all(buf)).await })
            .map_err(|_| TransportError::Timeout(timeout))?
            .map_err(eof_is_closed)
    }

    /// Reads whatever the socket has into a buffer and decodes from it (one read call per
    /// frame in the lockstep exchange, instead of one for the header and one for the
    /// payload). The header is checked as soon as its 16 bytes are in, so a length above the
    /// cap is refused before the payload is read.
    fn recv(&mut self) -> Result<Message, TransportError> {
        let deadline = tokio::time::Instant::now() + self.timeout;
        loop {
            if let Some((m, used)) = self.decoder.decode_slice(&self.rbuf)? {
                self.rbuf.drain(..used);
                return Ok(m);
            }
            self.rbuf.reserve(1 << 16);
            let (stream, rbuf, timeout) = (&mut self.stream, &mut self.rbuf, self.timeout);
            let n = self
                .rt
                .block_on(async { tokio::time::timeout_at(deadline, stream.read_buf(rbuf)).await })
                .map_err(|_| TransportError::Timeout(timeout))?
                .map_err(eof_is_closed)?;
            if n == 0 {
                return Err(TransportError::Closed);
            }
        }
    }

    fn set_max_payload(&mut self, max: u32) {
        self.decoder.max_payload = max;
    }
}
