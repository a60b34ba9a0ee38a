-- wrk script for GET rows of bench/http.sh: plain GET of the URL wrk was given; done() prints
-- one machine-readable line (see post.lua).
--   wrk -t2 -c4 -d5s --latency -s bench/wrk/get.lua http://127.0.0.1:PORT/v1/jobs/ID

wrk.method = "GET"

function done(summary, latency, requests)
   local e = summary.errors
   io.write(string.format(
      "MESHD_WRK requests=%d duration_us=%d rps=%.2f p50_us=%d p90_us=%d p99_us=%d max_us=%d " ..
      "non2xx=%d connect=%d read=%d write=%d timeout=%d bytes=%d\n",
      summary.requests, summary.duration, summary.requests / (summary.duration / 1e6),
      latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.max,
      e.status, e.connect, e.read, e.write, e.timeout, summary.bytes))
end
