"""A cache server (Bazel's HTTP protocol, in memory) that reads PUT bodies at about 3.2 MB/s, for
docs/BENCHMARKS.md's "Shared cache" row on slow servers: python3 docs/bench/slow_cache_server.py PORT"""
import http.server, sys, time
objects = {}
class H(http.server.BaseHTTPRequestHandler):
    def reply(self, code, body=b""):
        self.send_response(code); self.send_header("Content-Length", str(len(body))); self.end_headers()
        if self.command == "GET": self.wfile.write(body)
    def do_GET(self): self.reply(200, objects[self.path]) if self.path in objects else self.reply(404)
    def do_HEAD(self): self.reply(200 if self.path in objects else 404)
    def do_PUT(self):
        n = int(self.headers["Content-Length"]); data = b""
        while len(data) < n:  # about 3.2 MB/s
            piece = self.rfile.read(min(65536, n - len(data)))
            if not piece:  # the client went away (an interrupted kiln)
                return
            data += piece; time.sleep(0.02)
        objects[self.path] = data; self.reply(201)
    def log_message(self, *a): pass
http.server.HTTPServer(("127.0.0.1", int(sys.argv[1])), H).serve_forever()
