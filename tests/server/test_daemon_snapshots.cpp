// magalignd end to end: the frames of stage 2 and their pictures (docs/api.md,
// "Snapshots"): the list with t and alpha, the stored PNGs and what they show, pictures
// drawn on demand of the nearest frame, and a 400 naming the parameter for every bad one.
#include <cstdio>
#include <thread>
#include <tuple>

#include "daemon_harness.hpp"
#include "picture_pixels.hpp"
#include "png_reader.hpp"

namespace e2e {
namespace {

std::string id_path(std::int64_t id, const std::string& rest = "") { return "/jobs/" + std::to_string(id) + rest; }

json snapshot_spec(int count) {
  json s = small_spec("snapshots", 0.2);
  s["output"]["snapshot_count"] = count;
  return s;
}

// A valid PNG of width x height, or why not.
::testing::AssertionResult is_png(const Reply& r, int width, int height) {
  if (r.status != 200) return ::testing::AssertionFailure() << describe(r);
  if (r.content_type() != "image/png") return ::testing::AssertionFailure() << "Content-Type " << r.content_type();
  try {
    const auto d = png_reader::decode_png(r.body);
    if (d.width != width || d.height != height)
      return ::testing::AssertionFailure() << "a " << d.width << " x " << d.height << " PNG, expected " << width
                                           << " x " << height;
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "not a PNG: " << e.what();
  }
  return ::testing::AssertionSuccess();
}

// A time for the query, to the last bit.
std::string t_query(double t_s) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", t_s);
  return buf;
}

// The finished aligned_spec job's frames, once every picture is drawn.
json rendered_snapshots(Daemon& d, std::int64_t id) {
  Reply list;
  const bool drawn = poll_until(
      [&] {
        list = d.get(id_path(id, "/snapshots"));
        if (list.status != 200 || list.j["snapshots"].empty()) return false;
        for (const auto& s : list.j["snapshots"])
          if (!s.value("rendered", false)) return false;
        return true;
      },
      30s);
  EXPECT_TRUE(drawn) << describe(list);
  return list.j["snapshots"];
}

class DaemonSnapshots : public DaemonTest {};

TEST_F(DaemonSnapshots, AFinishedJobListsItsFramesWithTimeAndAlphaAndServesTheirPictures) {
  Daemon& d = start_daemon();
  const auto id = d.submit(snapshot_spec(4));
  const json job = d.wait_finished(id);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump().substr(0, 1000);

  // The start of stage 2, four intervals, the end; every picture drawn soon after.
  Reply list;
  ASSERT_TRUE(poll_until(
      [&] {
        list = d.get(id_path(id, "/snapshots"));
        if (list.status != 200) return false;
        for (const auto& s : list.j["snapshots"])
          if (!s.value("rendered", false)) return false;
        return true;
      },
      30s))
      << describe(list);
  EXPECT_EQ(list.j.value("job_id", 0), id);
  const json& snaps = list.j["snapshots"];
  ASSERT_EQ(snaps.size(), 5u) << list.body;
  EXPECT_EQ(snaps[0].value("t_s", -1.0), 0.0);
  EXPECT_EQ(snaps[0].value("step", -1), 0);
  EXPECT_NEAR(snaps[4].value("t_s", 0.0), 0.2e-6, 0.01e-6);
  for (std::size_t i = 0; i < snaps.size(); ++i) {
    SCOPED_TRACE("snapshot " + std::to_string(i));
    EXPECT_EQ(snaps[i].value("index", -1), static_cast<int>(i));
    const double a = snaps[i].value("alpha", -2.0);
    EXPECT_TRUE(a >= -1 && a <= 1) << a;
    if (i > 0) {
      EXPECT_GT(snaps[i].value("t_s", 0.0), snaps[i - 1].value("t_s", 0.0));
    }
    const std::string url = snaps[i].value("url", "");
    EXPECT_EQ(url, "/api/v1" + id_path(id, "/snapshots/" + std::to_string(i) + ".png"));
    EXPECT_TRUE(is_png(d.picture(url), 512, 512));
  }
  // The end frame is the state the summary describes; the field turns the bed towards it.
  EXPECT_DOUBLE_EQ(snaps[4].value("alpha", 0.0), job["summary"].value("alpha_final", 0.0));
  EXPECT_GT(snaps[4].value("alpha", 0.0), snaps[0].value("alpha", 0.0));

  EXPECT_TRUE(is_error(d.get(id_path(id, "/snapshots/5.png")), 404, "", "numbered 0 to 4"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/snapshots/x.png")), 404));
  EXPECT_TRUE(is_error(d.get(id_path(987654, "/snapshots")), 404));
  EXPECT_TRUE(is_error(d.get(id_path(987654, "/snapshots/0.png")), 404));
}

TEST_F(DaemonSnapshots, RenderDrawsTheNearestFrameOnDemandAtTheAskedSize) {
  Daemon& d = start_daemon();
  const auto id = d.submit(snapshot_spec(2));  // frames at 0, 0.1 and 0.2 us
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  const Reply list = d.get(id_path(id, "/snapshots"));
  ASSERT_EQ(list.j["snapshots"].size(), 3u) << list.body;
  const auto step_of = [&](int i) { return std::to_string(list.j["snapshots"][i].value("step", -1)); };

  const auto render = [&](const std::string& query) { return d.picture(kApi + id_path(id, "/render.png" + query)); };
  const Reply a = render("?t=0.03e-6&view=front&width=320&height=200");
  EXPECT_TRUE(is_png(a, 320, 200));
  EXPECT_EQ(a.header("X-Frame-Step"), step_of(0));
  const Reply b = render("?t=0.08e-6&view=top&width=64&height=4096&slab=2&arrows=1&legend=0");
  EXPECT_TRUE(is_png(b, 64, 4096));
  EXPECT_EQ(b.header("X-Frame-Step"), step_of(1));
  const Reply c = render("");  // the latest frame, 1024 x 1024
  EXPECT_TRUE(is_png(c, 1024, 1024));
  EXPECT_EQ(c.header("X-Frame-Step"), step_of(2));
  // The same frame and options give the same picture.
  EXPECT_EQ(render("?t=0.03e-6&view=front&width=320&height=200").body, a.body);
}

// docs/rendering.md: spheres coloured by cos phi on viridis. Read back from the pixels, the
// pictures of a bed that the field turns from alpha 0.5 to 0.99 show it: each snapshot's
// mean cos phi is its frame's alpha, and the last is the map's yellow end.
TEST_F(DaemonSnapshots, EachPictureShowsItsFramesAlignmentAndTheLastTheMapsAlignedEnd) {
  Daemon& d = start_daemon();
  const auto id = d.submit(aligned_spec());
  const json job = d.wait_finished(id);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump().substr(0, 1000);
  const json snaps = rendered_snapshots(d, id);
  ASSERT_EQ(snaps.size(), 5u) << snaps.dump();
  const double alpha_first = snaps.front().value("alpha", 0.0), alpha_last = snaps.back().value("alpha", 0.0);
  ASSERT_LT(alpha_first, 0.6);
  ASSERT_GT(alpha_last, 0.98) << "the run no longer ends aligned; the checks below need it";
  EXPECT_DOUBLE_EQ(alpha_last, job["summary"].value("alpha_final", 0.0));

  std::vector<picture_pixels::SphereColours> read;
  for (std::size_t i = 0; i < snaps.size(); ++i) {
    SCOPED_TRACE("snapshot " + std::to_string(i));
    const Reply png = d.picture(snaps[i].value("url", ""));
    ASSERT_TRUE(is_png(png, 512, 512));
    read.push_back(picture_pixels::read_spheres(png.body));
    const auto& r = read.back();
    EXPECT_GT(r.sphere_pixels, 512 * 512 / 20) << r.describe();  // the bed covers about a sixth
    EXPECT_GT(r.legend_x, 512 * 3 / 4) << "no colour bar on the right: " << r.describe();
    EXPECT_NEAR(r.mean_cos_phi(), snaps[i].value("alpha", 0.0), 0.08) << r.describe();
  }
  EXPECT_NEAR(read.back().mean_cos_phi() - read.front().mean_cos_phi(), alpha_last - alpha_first, 0.08);
  EXPECT_LT(read.front().share_at_least(0.9), 0.5) << read.front().describe();
  EXPECT_GT(read.back().share_at_least(0.9), 0.9) << read.back().describe();

  // Without the legend, drawn on demand: the same.
  const Reply bare = d.picture(kApi + id_path(id, "/render.png?legend=0&width=400&height=300"));
  ASSERT_TRUE(is_png(bare, 400, 300));
  EXPECT_EQ(bare.header("X-Frame-Step"), std::to_string(snaps.back().value("step", -1)));
  const auto r = picture_pixels::read_spheres(bare.body);
  EXPECT_EQ(r.legend_x, -1) << r.describe();
  EXPECT_GT(r.sphere_pixels, 400 * 300 / 20) << r.describe();
  EXPECT_NEAR(r.mean_cos_phi(), alpha_last, 0.08) << r.describe();
  EXPECT_GT(r.share_at_least(0.9), 0.9) << r.describe();
}

// render.png?t= draws the frame nearest t: between two frames, the picture of the nearer one,
// pixel for pixel the same as its snapshot (the same view and size) or as asking for its
// time exactly, and not the other's.
TEST_F(DaemonSnapshots, RenderBetweenTwoFramesDrawsTheNearerOne) {
  Daemon& d = start_daemon();
  const auto id = d.submit(aligned_spec());
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  const json snaps = rendered_snapshots(d, id);
  ASSERT_EQ(snaps.size(), 5u) << snaps.dump();
  const auto t_of = [&](int i) { return snaps[i].value("t_s", 0.0); };
  const auto snapshot = [&](int i) { return png_reader::decode_png(d.picture(snaps[i].value("url", "")).body); };
  const auto render = [&](double t_s, const std::string& options) {
    const Reply r = d.picture(kApi + id_path(id, "/render.png?t=" + t_query(t_s) + options));
    EXPECT_EQ(r.status, 200) << describe(r);
    return r;
  };
  using picture_pixels::differing_pixels;

  // Frames 1 and 2 (alpha about 0.86 and 0.97): a third of the way from one to the other.
  for (const auto& [nearer, other, t_s] : {std::tuple{1, 2, t_of(1) + (t_of(2) - t_of(1)) / 3},
                                           std::tuple{2, 1, t_of(2) - (t_of(2) - t_of(1)) / 3}}) {
    SCOPED_TRACE("t = " + t_query(t_s) + " s, nearer frame " + std::to_string(nearer));
    const Reply between = render(t_s, "&width=512&height=512");
    EXPECT_EQ(between.header("X-Frame-Step"), std::to_string(snaps[nearer].value("step", -1)));
    EXPECT_DOUBLE_EQ(std::stod(between.header("X-Frame-Time-S")), t_of(nearer));
    const auto picture = png_reader::decode_png(between.body);
    EXPECT_EQ(differing_pixels(picture, snapshot(nearer)), 0);
    EXPECT_GT(differing_pixels(picture, snapshot(other)), 1000);
    EXPECT_NEAR(picture_pixels::read_spheres(picture).mean_cos_phi(), snaps[nearer].value("alpha", 0.0), 0.04);

    const std::string bare = "&view=front&width=300&height=200&legend=0";
    const auto bare_between = png_reader::decode_png(render(t_s, bare).body);
    EXPECT_EQ(differing_pixels(bare_between, png_reader::decode_png(render(t_of(nearer), bare).body)), 0);
    EXPECT_GT(differing_pixels(bare_between, png_reader::decode_png(render(t_of(other), bare).body)), 500);
  }
}

// The "being drawn" answer of docs/api.md: 202, Retry-After in whole seconds, a JSON body.
::testing::AssertionResult is_drawing(const Reply& r) {
  if (r.status != 202) return ::testing::AssertionFailure() << "expected 202, got " << describe(r);
  if (std::atoi(r.header("Retry-After").c_str()) < 1)
    return ::testing::AssertionFailure() << "Retry-After \"" << r.header("Retry-After") << "\"";
  if (r.content_type().rfind("application/json", 0) != 0 || r.j.value("status", "") != "drawing")
    return ::testing::AssertionFailure() << "not the drawing body: " << r.content_type() << " " << r.body;
  return ::testing::AssertionSuccess();
}

double renders_total(const Daemon& d) { return metric(d.raw_get("/metrics").body, "magalign_renders_total").value_or(-1); }

// Pictures answer at once: one that takes longer than a tenth of a second (4096 x 4096:
// about a second here) is a 202 while the render thread goes on; the retry gets it, drawn
// once and kept. A full render queue is a 503 with Retry-After.
TEST_F(DaemonSnapshots, APictureNotDrawnAtOnceIsA202AndTheRetryGetsItDrawnOnce) {
  Daemon& d = start_daemon();
  const auto id = d.submit(snapshot_spec(1));
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  rendered_snapshots(d, id);
  const double drawn_before = renders_total(d);
  const std::string big = kApi + id_path(id, "/render.png?width=4096&height=4096");
  const Reply first = d.raw_get(big);
  ASSERT_TRUE(is_drawing(first));
  EXPECT_FALSE(first.header("X-Frame-Step").empty()) << "the frame being drawn is named";
  const Reply retried = d.picture(big);
  EXPECT_TRUE(is_png(retried, 4096, 4096));
  const Reply again = d.raw_get(big);
  EXPECT_TRUE(is_png(again, 4096, 4096)) << "kept for the next ask";
  EXPECT_EQ(again.body, retried.body);
  EXPECT_EQ(renders_total(d), drawn_before + 1) << "drawn once for all three asks";

  // Each ask of another picture starts a drawing; once 16 wait behind the one in hand, the
  // next is refused.
  std::vector<Reply> burst;
  for (int slab = 1; slab <= 24; ++slab) burst.push_back(d.raw_get(big + "&slab=" + std::to_string(slab)));
  int refused = 0;
  for (const Reply& r : burst) {
    if (r.status == 503) {
      ++refused;
      EXPECT_TRUE(is_error(r, 503, "", "busy"));
      EXPECT_GE(std::atoi(r.header("Retry-After").c_str()), 1) << "Retry-After \"" << r.header("Retry-After") << "\"";
    } else {
      EXPECT_TRUE(is_drawing(r));
    }
  }
  EXPECT_GT(refused, 0);
}

// A snapshot whose picture is not stored yet (the render thread is busy, here with large
// pictures of another job) is a 202 too; its picture is drawn ahead of the background work
// and stored, and the retry gets it.
TEST_F(DaemonSnapshots, ASnapshotNotDrawnYetIsA202AndTheRetryGetsItsStoredPicture) {
  Daemon& d = start_daemon();
  const auto done = d.submit(snapshot_spec(1));
  ASSERT_EQ(d.wait_finished(done).value("state", ""), "succeeded");
  json young_spec = long_spec("young");
  young_spec["output"]["snapshot_count"] = 100;  // a frame every 0.3 us of stage 2
  const auto young = d.submit(young_spec);
  d.wait_job(young, [](const json& j) { return j.value("stage", "") == "alignment"; }, "in stage 2", 60s);
  for (int slab = 1; slab <= 3; ++slab)
    ASSERT_TRUE(is_drawing(d.get(id_path(done, "/render.png?width=4096&height=4096&slab=" + std::to_string(slab)))));
  json waiting;
  ASSERT_TRUE(poll_until(
      [&] {
        const Reply list = d.get(id_path(young, "/snapshots"));
        for (const json& s : list.j["snapshots"])
          if (!s.value("rendered", true)) waiting = s;
        return !waiting.is_null();
      },
      10s))
      << "no frame waited for its picture";
  const std::string url = waiting.value("url", "");
  EXPECT_TRUE(is_drawing(d.raw_get(url)));
  EXPECT_TRUE(is_png(d.picture(url), 512, 512));
  const json listed = d.get(id_path(young, "/snapshots")).j["snapshots"][waiting.value("index", 0)];
  EXPECT_TRUE(listed.value("rendered", false)) << "stored: " << listed.dump();
  d.cancel(young);
}

TEST_F(DaemonSnapshots, EveryBadRenderParameterIsA400NamingIt) {
  Daemon& d = start_daemon();
  const auto id = d.submit(snapshot_spec(1));
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"view=side", "/query/view"},      {"view=", "/query/view"},        {"width=63", "/query/width"},
      {"width=4097", "/query/width"},    {"width=1e3", "/query/width"},   {"height=0", "/query/height"},
      {"height=big", "/query/height"},   {"slab=-1", "/query/slab"},      {"slab=nan", "/query/slab"},
      {"t=-1e-6", "/query/t"},           {"t=soon", "/query/t"},          {"arrows=yes", "/query/arrows"},
      {"legend=2", "/query/legend"},     {"colour=red", "/query/colour"},
  };
  for (const auto& [query, path] : bad) {
    SCOPED_TRACE(query);
    EXPECT_TRUE(is_error(d.get(id_path(id, "/render.png?" + query)), 400, path));
  }
  EXPECT_TRUE(is_error(d.get(id_path(987654, "/render.png")), 404));
  EXPECT_TRUE(is_error(d.raw_get("/api/v1/jobs/1/render.png/x"), 404));
  Reply post = to_reply(d.client()->Post("/api/v1" + id_path(id, "/render.png"), "", "text/plain"));
  EXPECT_TRUE(is_error(post, 405));
}

TEST_F(DaemonSnapshots, AJobBeforeStageTwoHasNoFramesYet) {
  Daemon& d = start_daemon(workers(1));
  const auto blocker = d.submit(long_spec("blocker"));
  const auto waiting = d.submit(snapshot_spec(2));
  const Reply list = d.get(id_path(waiting, "/snapshots"));
  ASSERT_EQ(list.status, 200) << describe(list);
  EXPECT_TRUE(list.j["snapshots"].empty()) << list.body;
  EXPECT_TRUE(is_error(d.get(id_path(waiting, "/render.png")), 404, "", "stage 2"));
  EXPECT_TRUE(is_error(d.get(id_path(waiting, "/snapshots/0.png")), 404, "", "stage 2"));
  d.post_empty(id_path(blocker, "/cancel"));
  d.post_empty(id_path(waiting, "/cancel"));
}

TEST_F(DaemonSnapshots, EachStoredPictureIsAnnouncedOnTheJobsEventStream) {
  Daemon& d = start_daemon();
  const auto id = d.submit(long_spec("announced"));
  d.wait_job(id, [](const json& j) { return j.value("stage", "") == "alignment"; }, "in stage 2", 60s);
  SseStream stream;
  std::thread reader([&] { stream = read_events(d, id_path(id, "/events"), 20s); });
  // The first frames of stage 2 are drawn within moments; then the job is cancelled, which
  // ends the stream.
  poll_until([&] { return d.get(id_path(id, "/snapshots")).j["snapshots"].size() >= 2; }, 30s);
  std::this_thread::sleep_for(1500ms);
  d.post_empty(id_path(id, "/cancel"));
  reader.join();
  int snapshots = 0;
  for (const auto& e : stream.events)
    if (e.event == "snapshot") {
      ++snapshots;
      EXPECT_EQ(e.j.value("job_id", 0), id) << e.data;
      EXPECT_TRUE(e.j.value("rendered", false)) << e.data;
      EXPECT_TRUE(is_png(d.picture(e.j.value("url", "")), 512, 512));
    }
  EXPECT_GE(snapshots, 1) << "no snapshot event among " << stream.events.size() << " events";
}

}  // namespace
}  // namespace e2e
