// One HTTP request to `wmfc serve` (serve/live_server.h) as a connection would deliver it:
// cpp-httplib's request line, header and multipart parsing under the server's limits, then the
// /classify handler (fps field, frame parts, image decoding, sizes) on a tiny untrained detector.
// Input: the raw request bytes.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "fuzz/fuzz_util.h"
#include "pipeline/live.h"
#include "serve/live_server.h"
#include "tests/pipeline/live_fixture.h"

WMFC_FUZZ_TARGET(fuzz_http) {
  using namespace wmfc;
  fuzz::silence_logs();
  // The fixture's detector: a native tokenizer and two world models of a few hundred weights,
  // bands with thresholds that make every classification run to its end.
  static test::LiveFixture* fixture = new test::LiveFixture();
  static const wmfc::DetectorParts detector =
      wmfc::load_detector_parts(fixture->write_bands("bands.json", 1e9, 1e9), {test::kMetric, 0.9});
  static LiveServer* server = [] {
    ServeOptions options;
    options.max_body_bytes = 1 << 20;
    options.max_frames = 8;
    return new LiveServer(detector, options);
  }();
  const std::string response =
      server->answer_raw(std::string(reinterpret_cast<const char*>(data), size));
  // Every request gets a status line, and never a 500: bad input is the client's error.
  if (!response.empty()) {
    fuzz::require(response.rfind("HTTP/1.1 ", 0) == 0, "a response without a status line");
    fuzz::require(response.find("HTTP/1.1 500") != 0, "a request answered 500");
  }
  return 0;
}
