//! The smallest HTTP/1.1 server `dcmrta watch` needs: `GET` requests on a loopback socket, one
//! short-lived thread per connection, every response complete with `Content-Length` and
//! `Connection: close`. Nothing else is spoken; anything else is answered 405 or 400.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Duration;

/// One response: status line, content type, body.
pub struct Response {
    /// `200 OK`, `404 Not Found`, ...
    pub status: &'static str,
    /// The `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

impl Response {
    /// 200 with `body` of type `content_type`.
    pub fn ok(content_type: &'static str, body: impl Into<Vec<u8>>) -> Self {
        Self {
            status: "200 OK",
            content_type,
            body: body.into(),
        }
    }

    /// An error status with a one-line text body.
    pub fn error(status: &'static str, text: &str) -> Self {
        Self {
            status,
            content_type: "text/plain; charset=utf-8",
            body: format!("{text}\n").into_bytes(),
        }
    }
}

/// How long a client may take to send its request.
const READ_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest request head read.
const MAX_HEAD: usize = 16 * 1024;

/// The path of a `GET` request read from `stream` (query string removed), or the response that
/// refuses it.
fn read_request(stream: &TcpStream) -> Result<String, Response> {
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    reader
        .read_line(&mut line)
        .map_err(|_| Response::error("400 Bad Request", "no request line"))?;
    let mut parts = line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    // The rest of the head, up to the blank line; its headers are not needed.
    let mut read = line.len();
    loop {
        let mut h = String::new();
        match reader.read_line(&mut h) {
            Ok(0) => break,
            Ok(n) => {
                read += n;
                if h == "\r\n" || h == "\n" {
                    break;
                }
                if read > MAX_HEAD {
                    return Err(Response::error(
                        "431 Request Header Fields Too Large",
                        "head too long",
                    ));
                }
            }
            Err(_) => {
                return Err(Response::error(
                    "400 Bad Request",
                    "request head unreadable",
                ));
            }
        }
    }
    if method != "GET" {
        return Err(Response::error("405 Method Not Allowed", "only GET"));
    }
    Ok(target.split('?').next().unwrap_or("/").to_string())
}

/// Answers the one request on `stream` with `route(path)`.
pub fn serve(stream: TcpStream, route: impl Fn(&str) -> Response) {
    let _ = stream.set_read_timeout(Some(READ_TIMEOUT));
    let _ = stream.set_write_timeout(Some(READ_TIMEOUT));
    let response = match read_request(&stream) {
        Ok(path) => route(&path),
        Err(refused) => refused,
    };
    let head = format!(
        "HTTP/1.1 {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        response.status,
        response.content_type,
        response.body.len()
    );
    let mut stream = stream;
    let _ = stream
        .write_all(head.as_bytes())
        .and_then(|()| stream.write_all(&response.body));
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;
    use std::net::TcpListener;

    fn ask(request: &[u8]) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let server = std::thread::spawn(move || {
            let (s, _) = listener.accept().unwrap();
            serve(s, |path| Response::ok("text/plain", format!("path={path}")));
        });
        let mut c = TcpStream::connect(addr).unwrap();
        c.write_all(request).unwrap();
        let mut out = String::new();
        c.read_to_string(&mut out).unwrap();
        server.join().unwrap();
        out
    }

    #[test]
    fn a_get_is_routed_by_its_path_without_the_query() {
        let out = ask(b"GET /scene.json?x=1 HTTP/1.1\r\nHost: a\r\n\r\n");
        assert!(out.starts_with("HTTP/1.1 200 OK\r\n"), "{out}");
        assert!(out.contains("Content-Length: 16\r\n"), "{out}");
        assert!(out.ends_with("\r\n\r\npath=/scene.json"), "{out}");
    }

    #[test]
    fn other_methods_are_refused_with_405() {
        let out = ask(b"POST / HTTP/1.1\r\nContent-Length: 0\r\n\r\n");
        assert!(out.starts_with("HTTP/1.1 405 "), "{out}");
    }
}
