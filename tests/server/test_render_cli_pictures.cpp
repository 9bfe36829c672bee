// What `magalign render` draws, read back from the pixels (docs/rendering.md): a run that
// the field turns from alpha 0.5 to 0.99 is drawn as it turns, frame by frame, its last
// frame in the map's yellow end, and --t draws the frame nearest that time. The sizes,
// exit codes and messages are test_render_cli.sh's.
#include <regex>
#include <tuple>

#include "daemon_harness.hpp"
#include "picture_pixels.hpp"
#include "png_reader.hpp"

namespace e2e {
namespace {

struct CliPicture {
  png_reader::DecodedPng png;
  long frame = -1;     // the index render drew
  double t_us = -1;    // its stage 2 time, as render reports it (3 significant digits)
  double alpha = -2;   // its alpha, likewise
};

class RenderCliPictures : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const fs::path spec = dir_->path() / "spec.json";
    std::ofstream(spec) << aligned_spec().dump(2);
    const int rc = run_command({MAGALIGN_CLI_PATH, "run", spec.string(), "--out", run().string(), "--quiet"},
                               dir_->path() / "run.log");
    ASSERT_EQ(rc, 0) << slurp(dir_->path() / "run.log");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path run() { return dir_->path() / "run"; }

  // `magalign render RUN ARGS... --width 512 --out FILE`, read back.
  static CliPicture render(const std::vector<std::string>& args) {
    static int n = 0;
    const fs::path out = dir_->path() / ("picture-" + std::to_string(n++) + ".png");
    const fs::path log = out.string() + ".log";
    std::vector<std::string> argv = {MAGALIGN_CLI_PATH, "render", run().string()};
    argv.insert(argv.end(), args.begin(), args.end());
    for (const char* a : {"--width", "512", "--out"}) argv.push_back(a);
    argv.push_back(out.string());
    CliPicture p;
    const int rc = run_command(argv, log);
    const std::string said = slurp(log);
    EXPECT_EQ(rc, 0) << said;
    // "frame 2 of 5 (t = 0.05 us), alpha 0.967"
    static const std::regex which(R"(frame (\d+) of \d+ \(t = ([0-9.e+-]+) us\), alpha ([0-9.e+-]+))");
    std::smatch m;
    if (!std::regex_search(said, m, which)) {
      ADD_FAILURE() << "render did not say which frame it drew: " << said;
      return p;
    }
    p.frame = std::stol(m[1]), p.t_us = std::stod(m[2]), p.alpha = std::stod(m[3]);
    p.png = png_reader::decode_png(slurp(out));
    return p;
  }

  static TempDir* dir_;
};
TempDir* RenderCliPictures::dir_ = nullptr;

TEST_F(RenderCliPictures, FirstToLastFrameTheSpheresShowTheirAlphaAndTheLastTheAlignedEnd) {
  const json summary = json::parse(slurp(run() / "summary.json"));
  const double alpha_final = summary.value("alpha_final", 0.0);
  ASSERT_GT(alpha_final, 0.98) << "the run no longer ends aligned; the checks below need it";

  const CliPicture last = render({}), first = render({"--frame", "0"});
  ASSERT_EQ(first.frame, 0);
  EXPECT_NEAR(last.alpha, alpha_final, 0.001);
  ASSERT_LT(first.alpha, 0.6);
  const auto l = picture_pixels::read_spheres(last.png), f = picture_pixels::read_spheres(first.png);
  for (const auto* r : {&l, &f}) {
    EXPECT_GT(r->sphere_pixels, 512 * 512 / 20) << r->describe();
    EXPECT_GT(r->legend_x, 512 * 3 / 4) << "no colour bar on the right: " << r->describe();
  }
  EXPECT_GT(l.share_at_least(0.9), 0.9) << l.describe();
  EXPECT_LT(f.share_at_least(0.9), 0.5) << f.describe();
  EXPECT_NEAR(l.mean_cos_phi(), last.alpha, 0.08) << l.describe();
  EXPECT_NEAR(f.mean_cos_phi(), first.alpha, 0.08) << f.describe();
  EXPECT_NEAR(l.mean_cos_phi() - f.mean_cos_phi(), last.alpha - first.alpha, 0.08);

  // Every frame between, in the front view.
  for (long k = 1; k < last.frame; ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const CliPicture p = render({"--frame", std::to_string(k), "--view", "front"});
    const auto r = picture_pixels::read_spheres(p.png);
    EXPECT_GT(r.sphere_pixels, 512 * 512 / 20) << r.describe();
    EXPECT_NEAR(r.mean_cos_phi(), p.alpha, 0.08) << r.describe();
  }
}

TEST_F(RenderCliPictures, TDrawsTheFrameNearestThatTime) {
  const CliPicture one = render({"--frame", "1"}), two = render({"--frame", "2"});
  ASSERT_GT(two.t_us, one.t_us);
  using picture_pixels::differing_pixels;
  for (const auto& [nearer, other, t_us] : {std::tuple{&one, &two, one.t_us + (two.t_us - one.t_us) / 3},
                                            std::tuple{&two, &one, two.t_us - (two.t_us - one.t_us) / 3}}) {
    SCOPED_TRACE("--t " + std::to_string(t_us) + ", nearer frame " + std::to_string(nearer->frame));
    const CliPicture p = render({"--t", std::to_string(t_us)});
    EXPECT_EQ(p.frame, nearer->frame);
    EXPECT_EQ(differing_pixels(p.png, nearer->png), 0);
    EXPECT_GT(differing_pixels(p.png, other->png), 1000);
    EXPECT_NEAR(picture_pixels::read_spheres(p.png).mean_cos_phi(), nearer->alpha, 0.04);
  }
}

}  // namespace
}  // namespace e2e
