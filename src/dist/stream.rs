//! Segment delivery that overlaps ray casting: the paper's overlap of casting and
//! compositing (Ma 1996, §4), where segments are sent while the rank goes on casting.
//!
//! The image's pixels are cut into `bands` equal runs in pixel order, the same cut on
//! every rank. A part frame is marched window by window in pixel order
//! (src/gpu/renderer.rs `render_segments_streamed`); once a rank's march has passed the
//! end of a band, that band's segments go to their pixels' owners by non-blocking sends,
//! and whenever the rank waits on its device it receives what other ranks have sent it.
//! Every rank sends exactly one message (possibly empty) per band to every other rank,
//! so each knows it has everything after `bands · (ranks − 1)` messages; MPI keeps the
//! messages of one sender in order, and a frame's messages are all received before the
//! next frame's barrier, so frames cannot mix.
//!
//! MPI progresses only inside MPI calls (MPICH has no progress thread by default), which
//! is why the receives and the tests of the sends run in the device wait's idle calls.

use super::render::{decode, encode, Delivery, SEGMENT_WORDS};
use crate::composite::ownership::Ownership;
use crate::gpu::renderer::{RaySegment, SegmentStream};
use mpi::point_to_point::MatchedReceiveVec;
use mpi::request::{LocalScope, Request};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::time::Instant;

/// The tag of band messages (distinct from the scatter's untagged sends).
const BAND_TAG: i32 = 0x7e7c;

/// What a streamed delivery moved, and where its time went.
#[derive(Debug, Clone, Copy, Default)]
pub struct StreamedDelivery {
    pub delivery: Delivery,
    /// Seconds spent in MPI calls while the part was still being cast (hidden behind
    /// the device's work when the device runs apart from this thread).
    pub overlapped_seconds: f64,
    /// Seconds from the end of casting until every segment had arrived and every send
    /// had completed: the delivery the frame waits for.
    pub exposed_seconds: f64,
}

/// Casts a part with `cast` (which gives its segments to the stream) and delivers the
/// segments band by band meanwhile. Returns `cast`'s result, the segments this rank
/// owns (its own included, from all ranks), and what the delivery moved. Every rank
/// must call it with the same `bands`, `ownership` and size, and all ranks must call it
/// even when their cast fails (the remaining bands then go out empty), so that no rank
/// waits forever; the caller agrees on success afterwards.
pub fn deliver_while_casting<T>(
    world: &SimpleCommunicator,
    ownership: Ownership,
    (width, height): (u32, u32),
    bands: usize,
    cast: impl FnOnce(&mut dyn SegmentStream) -> T,
) -> (T, Vec<RaySegment>, StreamedDelivery) {
    let ranks = world.size() as usize;
    let pixels = (width as u64 * height as u64).max(1);
    let band_pixels = pixels.div_ceil(bands.max(1) as u64);
    let bands = pixels.div_ceil(band_pixels) as usize;
    // Every band's send buffers, one per rank: they outlive the scope of the sends.
    let mut buffers: Vec<Vec<Vec<u32>>> = (0..bands).map(|_| vec![Vec::new(); ranks]).collect();
    mpi::request::scope(|scope| {
        let mut streamer = Streamer {
            world,
            scope,
            ownership,
            width,
            height,
            ranks,
            me: world.rank() as usize,
            band_pixels,
            bands,
            rows: buffers.iter_mut(),
            open: None,
            next: 0,
            sends: Vec::new(),
            owned: Vec::new(),
            expected: bands * (ranks - 1),
            received: 0,
            delivery: Delivery::default(),
            mpi_seconds: 0.0,
        };
        let result = cast(&mut streamer);
        let overlapped_seconds = streamer.mpi_seconds;
        let start = Instant::now();
        streamer.finish();
        let stats = StreamedDelivery {
            delivery: streamer.delivery,
            overlapped_seconds,
            exposed_seconds: start.elapsed().as_secs_f64(),
        };
        (result, std::mem::take(&mut streamer.owned), stats)
    })
}

/// The state of one frame's banded delivery (see the module notes).
struct Streamer<'a, 'w, 'b: 'a> {
    world: &'w SimpleCommunicator,
    scope: &'w LocalScope<'a>,
    ownership: Ownership,
    width: u32,
    height: u32,
    ranks: usize,
    me: usize,
    band_pixels: u64,
    bands: usize,
    /// The bands not yet opened; `open` is band `next`'s buffers once a segment needs them.
    rows: std::slice::IterMut<'b, Vec<Vec<u32>>>,
    open: Option<&'b mut Vec<Vec<u32>>>,
    /// Bands `0..next` are posted.
    next: usize,
    sends: Vec<Request<'a, [u32], &'w LocalScope<'a>>>,
    /// Segments this rank owns: its own, and what it has received.
    owned: Vec<RaySegment>,
    expected: usize,
    received: usize,
    delivery: Delivery,
    mpi_seconds: f64,
}

impl<'a, 'w, 'b: 'a> Streamer<'a, 'w, 'b> {
    /// Posts band `next`'s sends (one to every other rank, empty ones included).
    fn post_next(&mut self) {
        let row: &'b Vec<Vec<u32>> = match self.open.take() {
            Some(row) => row,
            None => self.rows.next().expect("one buffer row per band"),
        };
        for (rank, words) in row.iter().enumerate() {
            if rank == self.me {
                continue;
            }
            self.delivery.segments_sent += (words.len() / SEGMENT_WORDS) as u64;
            self.delivery.bytes_sent += words.len() as u64 * 4;
            let to = self.world.process_at_rank(rank as i32);
            self.sends
                .push(to.immediate_send_with_tag(self.scope, &words[..], BAND_TAG));
        }
        self.next += 1;
    }

    /// Band `band`'s buffers, the bands before it posted.
    fn row(&mut self, band: usize) -> &mut Vec<Vec<u32>> {
        assert!(band >= self.next, "band {band} was posted already");
        while self.next < band {
            self.post_next();
        }
        if self.open.is_none() {
            self.open = self.rows.next();
        }
        self.open.as_mut().expect("one buffer row per band")
    }

    /// Receives what has arrived and retires the sends that have completed.
    fn progress(&mut self) {
        let start = Instant::now();
        while self.received < self.expected {
            let any = self.world.any_process();
            let Some(probed) = any.immediate_matched_probe_with_tag(BAND_TAG) else {
                break;
            };
            let (words, _) = probed.matched_receive_vec::<u32>();
            self.delivery.segments_received += (words.len() / SEGMENT_WORDS) as u64;
            self.owned
                .extend(words.chunks_exact(SEGMENT_WORDS).map(decode));
            self.received += 1;
        }
        let mut pending = Vec::with_capacity(self.sends.len());
        for send in self.sends.drain(..) {
            if let Err(send) = send.test() {
                pending.push(send);
            }
        }
        self.sends = pending;
        self.mpi_seconds += start.elapsed().as_secs_f64();
    }

    /// Posts every band left and waits, yielding the core, until all has arrived.
    fn finish(&mut self) {
        while self.next < self.bands {
            self.post_next();
        }
        loop {
            self.progress();
            if self.received == self.expected && self.sends.is_empty() {
                return;
            }
            std::thread::yield_now();
        }
    }
}

impl<'a, 'w, 'b: 'a> SegmentStream for Streamer<'a, 'w, 'b> {
    fn window(&mut self, segments: Vec<RaySegment>, pixels_done: u32) {
        let (width, height, ranks) = (self.width, self.height, self.ranks);
        for s in segments {
            let owner = self.ownership.owner(s.pixel, width, height, ranks);
            if owner == self.me {
                self.owned.push(s);
            } else {
                let band = (s.pixel as u64 / self.band_pixels) as usize;
                self.row(band)[owner].extend(encode(&s));
            }
        }
        // Post the bands the march has passed.
        while self.next < self.bands
            && (self.next as u64 + 1) * self.band_pixels <= pixels_done as u64
        {
            self.post_next();
        }
        self.progress();
    }

    fn idle(&mut self) {
        self.progress();
    }
}
