// magalignd end to end: a stored frame for the dashboard's 3D viewer and for other
// programs (GET /jobs/{id}/frames/{n}, docs/api.md), kept by the browser through its ETag,
// and the pole figure of a snapshot (GET /jobs/{id}/snapshots/{n}/pole-figure.png); a 404
// for a frame that is not there, a 400 naming the parameter for a bad one.
#include <cstring>

#include "daemon_harness.hpp"
#include "png_reader.hpp"

namespace e2e {
namespace {

std::string id_path(std::int64_t id, const std::string& rest = "") { return "/jobs/" + std::to_string(id) + rest; }

template <class T>
T at(const std::string& b, std::size_t offset) {
  T v{};
  if (offset + sizeof v <= b.size()) std::memcpy(&v, b.data() + offset, sizeof v);
  return v;
}

class DaemonFrames : public DaemonTest {};

TEST_F(DaemonFrames, EveryStoredFrameIsServedForTheViewerAndOtherProgramsAndItsPoleFigureAsPng) {
  Daemon& d = start_daemon();
  const auto id = d.submit(aligned_spec());
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  const json snaps = d.get(id_path(id, "/snapshots")).j["snapshots"];
  ASSERT_GE(snaps.size(), 2u);

  for (std::size_t k : {std::size_t{0}, snaps.size() - 1}) {
    const Reply r = d.get(id_path(id, "/frames/" + std::to_string(k)));
    ASSERT_EQ(r.status, 200) << describe(r);
    EXPECT_EQ(r.content_type(), "application/octet-stream");
    ASSERT_EQ(r.body.substr(0, 8), "MAGVIEW1");
    const auto n = at<std::uint32_t>(r.body, 8);
    EXPECT_EQ(n, 60u);
    ASSERT_EQ(r.body.size(), 1112u + 36 * n);
    EXPECT_EQ(at<double>(r.body, 16), snaps[k]["step"].get<double>());
    EXPECT_EQ(at<double>(r.body, 24), snaps[k]["t_s"].get<double>());
    EXPECT_EQ(at<double>(r.body, 32), snaps[k]["alpha"].get<double>());
    // alpha is the mean cos phi of the bodies, here one sphere each.
    double sum = 0;
    for (std::uint32_t i = 0; i < n; ++i) sum += at<float>(r.body, 1112 + 28 * n + 4 * i);
    EXPECT_NEAR(sum / n, snaps[k]["alpha"].get<double>(), 1e-5);

    // Kept by the browser: the same ETag answers 304 without a body.
    const std::string etag = r.header("ETag");
    ASSERT_FALSE(etag.empty());
    EXPECT_EQ(r.header("Cache-Control"), "private, no-cache");
    const auto again = d.client()->Get(kApi + id_path(id, "/frames/" + std::to_string(k)), {{"If-None-Match", etag}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304);
    EXPECT_TRUE(again->body.empty());
  }
  const Reply first = d.get(id_path(id, "/frames/0")), last = d.get(id_path(id, "/frames/" + std::to_string(snaps.size() - 1)));
  EXPECT_NE(first.header("ETag"), last.header("ETag"));

  const Reply xyz = d.get(id_path(id, "/frames/0?format=extxyz"));
  ASSERT_EQ(xyz.status, 200) << describe(xyz);
  EXPECT_EQ(xyz.body.substr(0, 3), "60\n");
  EXPECT_NE(xyz.body.find("Properties=species:S:1:pos:R:3:radius:R:1:moment:R:3:cos_phi:R:1:body:I:1"), std::string::npos);
  EXPECT_EQ(xyz.header("Content-Disposition"), "inline; filename=\"job-" + std::to_string(id) + "-frame-0.xyz\"");
  const Reply dump = d.get(id_path(id, "/frames/0?format=lammps-dump"));
  ASSERT_EQ(dump.status, 200);
  EXPECT_EQ(dump.body.substr(0, 15), "ITEM: TIMESTEP\n");
  const Reply vtp = d.get(id_path(id, "/frames/0?format=vtp"));
  ASSERT_EQ(vtp.status, 200);
  EXPECT_EQ(vtp.content_type(), "application/xml; charset=utf-8");
  EXPECT_NE(vtp.body.find("<Piece NumberOfPoints=\"60\" NumberOfVerts=\"60\">"), std::string::npos);

  // The pole figure: twice as wide as high.
  for (const auto& [query, w, h] : {std::tuple{"", 1200, 600}, std::tuple{"?height=400", 800, 400}}) {
    const Reply pf = d.get(id_path(id, std::string("/snapshots/1/pole-figure.png") + query));
    ASSERT_EQ(pf.status, 200) << describe(pf);
    EXPECT_EQ(pf.content_type(), "image/png");
    const auto png = png_reader::decode_png(pf.body);
    EXPECT_EQ(png.width, w);
    EXPECT_EQ(png.height, h);
  }

  // What is not there is a 404, a bad parameter a 400 naming it.
  const std::string count = std::to_string(snaps.size());
  EXPECT_TRUE(is_error(d.get(id_path(id, "/frames/" + count)), 404, "", "numbered 0 to "));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/frames/-1")), 404, "", "has no frame"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/frames/x")), 404, "", "has no frame"));
  EXPECT_TRUE(is_error(d.get(id_path(999, "/frames/0")), 404, "", "no job 999"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/frames/0?format=xyz")), 400, "/query/format", "extxyz"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/frames/0?view=top")), 400, "/query/view", "unknown query parameter"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/snapshots/" + count + "/pole-figure.png")), 404, "", "has no snapshot"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/snapshots/0/pole-figure.png?height=100")), 400, "/query/height", "320"));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/snapshots/0/pole-figure.png?width=100")), 400, "/query/width"));
  EXPECT_TRUE(is_error(d.post_empty(id_path(id, "/frames/0")), 405, "", "GET"));
}

}  // namespace
}  // namespace e2e
