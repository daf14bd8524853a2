//! The [`TrajectoryReader`]: a log's header, then its frames one by one.

use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

use super::format::{
    EVENT_BYTES, Event, FORMAT_VERSION, FRAME_HEAD_BYTES, Frame, FrameHead, Header, MAGIC,
    MAX_HEADER_BYTES, ROBOT_BYTES, RobotRecord, TrajectoryError, u32_at,
};

/// Reads a log frame by frame.
pub struct TrajectoryReader {
    input: BufReader<File>,
    header: Header,
    truncated: bool,
    buf: Vec<u8>,
}

impl TrajectoryReader {
    /// Opens the log at `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self, TrajectoryError> {
        let mut input = BufReader::with_capacity(1 << 16, File::open(path)?);
        let mut magic = [0u8; 8];
        if read_full(&mut input, &mut magic)? != magic.len() || magic != MAGIC {
            return Err(TrajectoryError::NotATrajectory);
        }
        let mut len = [0u8; 4];
        if read_full(&mut input, &mut len)? != len.len() {
            return Err(TrajectoryError::Header(
                "file ends inside the header".into(),
            ));
        }
        let len = u32::from_le_bytes(len);
        if len > MAX_HEADER_BYTES {
            return Err(TrajectoryError::Header(format!(
                "length {len} is too large"
            )));
        }
        let mut text = vec![0u8; len as usize];
        if read_full(&mut input, &mut text)? != text.len() {
            return Err(TrajectoryError::Header(
                "file ends inside the header".into(),
            ));
        }
        let header: Header =
            serde_json::from_slice(&text).map_err(|e| TrajectoryError::Header(e.to_string()))?;
        if header.version != FORMAT_VERSION {
            return Err(TrajectoryError::Version(header.version));
        }
        Ok(Self {
            input,
            header,
            truncated: false,
            buf: Vec::new(),
        })
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// True when the log ended inside a frame (the writer was stopped mid-write).
    pub fn truncated(&self) -> bool {
        self.truncated
    }

    /// Reads the next frame into `frame`; false at the end of the log.
    pub fn next_frame(&mut self, frame: &mut Frame) -> Result<bool, TrajectoryError> {
        let mut head = [0u8; FRAME_HEAD_BYTES];
        match read_full(&mut self.input, &mut head)? {
            0 => return Ok(false),
            n if n < head.len() => {
                self.truncated = true;
                return Ok(false);
            }
            _ => {}
        }
        let head = FrameHead::decode(&head);
        let (n_open, n_events) = (head.n_open as usize, head.n_events as usize);
        let n = self.header.robots;
        let body = n * ROBOT_BYTES + n_open * 4 + n_events * EVENT_BYTES;
        self.buf.resize(body, 0);
        if read_full(&mut self.input, &mut self.buf)? != body {
            self.truncated = true;
            return Ok(false);
        }
        frame.tick = head.tick;
        frame.delivered = head.delivered;
        let b = &self.buf;
        frame.robots.clear();
        frame
            .robots
            .extend((0..n).map(|i| RobotRecord::decode(&b[i * ROBOT_BYTES..])));
        let o = n * ROBOT_BYTES;
        frame.open.clear();
        frame.open.extend((0..n_open).map(|i| u32_at(b, o + 4 * i)));
        let o = o + n_open * 4;
        frame.events.clear();
        for i in 0..n_events {
            frame.events.push(Event::decode(&b[o + i * EVENT_BYTES..])?);
        }
        Ok(true)
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::super::test_support::{read_all, scratch, step_with, world};
    use super::super::{FILE_NAME, TrajectoryWriter};
    use super::*;

    #[test]
    fn truncated_log_reads_to_its_last_whole_frame() {
        let dir = scratch("truncated");
        let path = dir.join(FILE_NAME);
        let mut w = world(3);
        let mut log = TrajectoryWriter::create(&path, &w, "sim", 1).unwrap();
        for _ in 0..5 {
            step_with(&mut w, |_, _| Vec2::new(0.1, 0.0));
            log.record(&w).unwrap();
        }
        log.finish(&w).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
        let (_, frames, truncated) = read_all(&path);
        assert!(truncated);
        assert_eq!(frames.len(), 5);
        std::fs::write(&path, b"not a log").unwrap();
        assert!(matches!(
            TrajectoryReader::open(&path),
            Err(TrajectoryError::NotATrajectory)
        ));
    }
}
