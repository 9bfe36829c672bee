// magalignd end to end: the frames of stage 2 and their pictures (docs/api.md,
// "Snapshots"): the list with t and alpha, the stored PNGs, pictures drawn on demand, and
// a 400 naming the parameter for every bad one.
#include <thread>

#include "daemon_harness.hpp"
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
    EXPECT_TRUE(is_png(d.raw_get(url), 512, 512));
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

  const Reply a = d.get(id_path(id, "/render.png?t=0.03e-6&view=front&width=320&height=200"));
  EXPECT_TRUE(is_png(a, 320, 200));
  EXPECT_EQ(a.header("X-Frame-Step"), step_of(0));
  const Reply b = d.get(id_path(id, "/render.png?t=0.08e-6&view=top&width=64&height=4096&slab=2&arrows=1&legend=0"));
  EXPECT_TRUE(is_png(b, 64, 4096));
  EXPECT_EQ(b.header("X-Frame-Step"), step_of(1));
  const Reply c = d.get(id_path(id, "/render.png"));  // the latest frame, 1024 x 1024
  EXPECT_TRUE(is_png(c, 1024, 1024));
  EXPECT_EQ(c.header("X-Frame-Step"), step_of(2));
  // The same frame and options give the same picture.
  EXPECT_EQ(d.get(id_path(id, "/render.png?t=0.03e-6&view=front&width=320&height=200")).body, a.body);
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
      EXPECT_TRUE(is_png(d.raw_get(e.j.value("url", "")), 512, 512));
    }
  EXPECT_GE(snapshots, 1) << "no snapshot event among " << stream.events.size() << " events";
}

}  // namespace
}  // namespace e2e
