// The daemon's render thread: snapshot pictures of stored frames drawn in the background
// and kept, requests someone waits for served first, and every failure reported (never a
// crash of the thread).
#include "render_service.hpp"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "frame_file.hpp"
#include "png_reader.hpp"
#include "renderer.hpp"

namespace magalign {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

class RenderServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("magalign-render-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    store_ = std::make_unique<JobStore>(dir_ / "jobs.db");
    job_ = store_->create_job("r", "{}", 0);
  }
  void TearDown() override {
    store_.reset();
    fs::remove_all(dir_);
  }
  // Two spheres in a 4 d box, one along the field and one across it.
  void store_frame(long step, double t_s) {
    Frame f;
    f.step = step;
    f.t_s = t_s;
    f.alpha = 0.5;
    f.side_m = f.lid_m = 4e-6;
    f.centre_m = {{1e-6, 2e-6, 1e-6}, {3e-6, 2e-6, 1e-6}};
    f.moment_dir = {{0, 0, 1}, {1, 0, 0}};
    f.radius_m = {0.5e-6, 0.5e-6};
    f.body = {0, 1};
    store_->save_frame(job_, {step, t_s, f.alpha, false}, encode_frame(f));
  }

  fs::path dir_;
  std::unique_ptr<JobStore> store_;
  std::int64_t job_ = 0;
};

TEST_F(RenderServiceTest, SnapshotsAreDrawnInTheBackgroundStoredAndAnnounced) {
  store_frame(0, 0);
  store_frame(10, 1e-9);
  RenderService render(*store_);
  std::mutex m;
  std::vector<long> announced;
  render.set_snapshot_listener([&](std::int64_t job, long step) {
    EXPECT_EQ(job, job_);
    std::lock_guard lock(m);
    announced.push_back(step);
  });
  render.start();
  render.enqueue_snapshot(job_, 0);
  render.enqueue_snapshot(job_, 10);
  render.enqueue_snapshot(job_, 99);  // no such frame: skipped
  // A waited-for request is queued behind nothing but the picture in hand.
  const std::string png = render.render(job_, 10, snapshot_render_options()).get();
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (store_->frames_without_png().size() > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(10ms);
  render.stop();
  EXPECT_TRUE(store_->frames_without_png().empty());
  const auto stored = store_->frame_png(job_, 10);
  ASSERT_TRUE(stored);
  EXPECT_EQ(*stored, png);  // the same frame and options draw the same picture
  const auto d = png_reader::decode_png(*stored);
  EXPECT_EQ(d.width, 512);
  EXPECT_EQ(d.height, 512);
  EXPECT_EQ(announced, (std::vector<long>{0, 10}));
  EXPECT_EQ(render.rendered_total(), 3);
}

TEST_F(RenderServiceTest, AnAlreadyDrawnSnapshotIsNotDrawnAgain) {
  store_frame(0, 0);
  store_->save_frame_png(job_, 0, "kept");
  RenderService render(*store_);
  render.start();
  render.enqueue_snapshot(job_, 0);
  // Once the thread has taken it, a request behind it ends after it (one thread).
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (render.depth() > 0 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(1ms);
  render.render(job_, 0, snapshot_render_options()).get();
  render.stop();
  EXPECT_EQ(store_->frame_png(job_, 0), "kept");
  EXPECT_EQ(render.rendered_total(), 1) << "only the waited-for picture was drawn";
}

TEST_F(RenderServiceTest, FailuresReachTheOneWhoAskedAndTheThreadRunsOn) {
  store_frame(0, 0);
  RenderService render(*store_, 2);
  render.start();
  EXPECT_THROW(render.render(job_, 5, snapshot_render_options()).get(), FrameGone);
  RenderOptions tiny = snapshot_render_options();
  tiny.width = 10;
  EXPECT_THROW(render.render(job_, 0, tiny).get(), std::invalid_argument);
  RenderOptions o = snapshot_render_options();
  o.width = 200, o.height = 100;
  const auto d = png_reader::decode_png(render.render(job_, 0, o).get());
  EXPECT_EQ(d.width, 200);
  EXPECT_EQ(d.height, 100);
  EXPECT_FALSE(store_->frame_png(job_, 0)) << "an on-demand picture is not stored as the snapshot";
  render.stop();
  EXPECT_THROW(render.render(job_, 0, o), RenderBusy) << "a stopped service takes no more work";
}

TEST_F(RenderServiceTest, AFullQueueRefusesAtOnce) {
  store_frame(0, 0);
  RenderService render(*store_, 1);  // not started: nothing is taken off the queue
  auto first = render.render(job_, 0, snapshot_render_options());
  EXPECT_THROW(render.render(job_, 0, snapshot_render_options()), RenderBusy);
  EXPECT_EQ(render.depth(), 1u);
  render.stop();
  EXPECT_THROW(first.get(), RenderBusy) << "waiting requests are answered when the service stops";
}

// picture() answers an HTTP handler, which must not wait: a picture not drawn within the
// budget is drawn on and kept, so that the next ask gets it, drawn once.
TEST_F(RenderServiceTest, APictureNotDrawnWithinTheBudgetIsKeptForTheNextAsk) {
  store_frame(0, 0);
  RenderService render(*store_);  // not started yet: nothing is drawn
  const RenderOptions o = snapshot_render_options();
  EXPECT_EQ(render.picture(job_, 0, o, false, 0ms), std::nullopt);
  EXPECT_EQ(render.picture(job_, 0, o, false, 0ms), std::nullopt) << "still being drawn";
  EXPECT_EQ(render.depth(), 1u) << "one drawing for both asks";
  render.start();
  const auto png = render.picture(job_, 0, o, false, 30s);
  ASSERT_TRUE(png);
  EXPECT_EQ(png_reader::decode_png(*png).width, 512);
  EXPECT_EQ(render.picture(job_, 0, o, false, 0ms), png) << "kept";
  EXPECT_EQ(render.rendered_total(), 1);

  RenderOptions bare = o;
  bare.legend = false;
  EXPECT_NE(render.picture(job_, 0, bare, false, 30s), png) << "other options, another picture";
  EXPECT_FALSE(store_->frame_png(job_, 0));
  EXPECT_EQ(render.picture(job_, 0, o, true, 30s), png) << "drawn again to be stored";
  EXPECT_EQ(store_->frame_png(job_, 0), png);
  EXPECT_EQ(render.rendered_total(), 3);
}

// A drawing that failed is not a picture still being drawn: the next ask gets its error,
// and the ask after that draws again.
TEST_F(RenderServiceTest, AFailedPictureReachesTheNextAskThenIsDrawnAgain) {
  RenderService render(*store_);
  const RenderOptions o = snapshot_render_options();
  EXPECT_EQ(render.picture(job_, 5, o, false, 0ms), std::nullopt);  // there is no frame 5 (yet)
  render.start();
  EXPECT_THROW(render.picture(job_, 5, o, false, 30s), FrameGone);
  store_frame(5, 1e-9);
  const auto png = render.picture(job_, 5, o, false, 30s);
  ASSERT_TRUE(png) << "drawn again, now that the frame is there";
  EXPECT_EQ(png_reader::decode_png(*png).width, 512);
}

TEST_F(RenderServiceTest, OnlySoManyPicturesAreKeptTheLeastRecentlyAskedForGoFirst) {
  store_frame(0, 0);
  const auto ask = [&](RenderService& render, int width) {
    RenderOptions o = snapshot_render_options();
    o.width = width;
    ASSERT_TRUE(render.picture(job_, 0, o, false, 30s));
  };
  RenderService two(*store_, 16, {}, 2);  // two pictures kept
  two.start();
  ask(two, 100);
  ask(two, 200);
  ask(two, 100);
  EXPECT_EQ(two.rendered_total(), 2);
  ask(two, 300);  // 200 was asked for longest ago: it goes
  ask(two, 100);
  EXPECT_EQ(two.rendered_total(), 3) << "100 kept";
  ask(two, 200);
  EXPECT_EQ(two.rendered_total(), 4) << "200 dropped and drawn again";

  RenderService one_byte(*store_, 16, {}, 32, 1);  // a finished picture stays until another drawing starts
  one_byte.start();
  ask(one_byte, 100);
  ask(one_byte, 100);
  EXPECT_EQ(one_byte.rendered_total(), 1);
  ask(one_byte, 200);
  ask(one_byte, 100);
  EXPECT_EQ(one_byte.rendered_total(), 3);
}

}  // namespace
}  // namespace magalign
