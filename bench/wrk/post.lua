-- wrk script for the POST rows of bench/http.sh: sends the file named after `--` as the body
-- of every request, with the given Content-Type (default model/obj).
--   wrk -t2 -c4 -d5s --latency -s bench/wrk/post.lua \
--       'http://127.0.0.1:PORT/v1/process?operation=curvature' -- MESH.obj [CONTENT-TYPE]
-- done() prints one line, "MESHD_WRK key=value ...", that http.sh reads (latencies in µs;
-- non2xx is wrk's count of responses with status >= 400).

wrk.method = "POST"

-- wrk calls init(args) in each thread before it formats the request, so the body set here
-- is in the request (wrk adds Content-Length).
function init(args)
   local path = args[1]
   if not path then
      io.stderr:write("post.lua: usage: wrk ... -s post.lua URL -- FILE [CONTENT-TYPE]\n")
      os.exit(2)
   end
   local f, err = io.open(path, "rb")
   if not f then
      io.stderr:write("post.lua: " .. tostring(err) .. "\n")
      os.exit(2)
   end
   wrk.body = f:read("*a")
   f:close()
   wrk.headers["Content-Type"] = args[2] or "model/obj"
end

function done(summary, latency, requests)
   local e = summary.errors
   io.write(string.format(
      "MESHD_WRK requests=%d duration_us=%d rps=%.2f p50_us=%d p90_us=%d p99_us=%d max_us=%d " ..
      "non2xx=%d connect=%d read=%d write=%d timeout=%d bytes=%d\n",
      summary.requests, summary.duration, summary.requests / (summary.duration / 1e6),
      latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.max,
      e.status, e.connect, e.read, e.write, e.timeout, summary.bytes))
end
