// The CPU line plots: data lands where the axes say, error bars have their length,
// log axes put decades evenly, the box clips, and bad input is refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "canvas.hpp"
#include "plot.hpp"

namespace magalign {
namespace {

bool is(const Rgb& a, const Rgb& b) {
  for (int i = 0; i < 3; ++i)
    if (std::abs(a[i] - b[i]) > 1.5f / 255) return false;
  return true;
}

Rgb pixel(Plot& p, double x, double y) {
  return Canvas{p.image}.at(static_cast<int>(std::floor(x)), static_cast<int>(std::floor(y)));
}

PlotOptions unit_range() {
  PlotOptions o;
  o.y_min = 0, o.y_max = 1;
  o.markers = false;
  return o;
}

TEST(Plot, AHorizontalLineIsDrawnAtItsHeightAndNowhereElse) {
  Plot p = draw_plot({{"", {0, 1}, {0.5, 0.5}, {}}}, unit_range());
  ASSERT_EQ(p.image.width, 1200);
  ASSERT_EQ(p.image.height, 800);
  const Rgb c = plot_colour(0);
  for (double x : {0.1, 0.5, 0.9}) {
    EXPECT_TRUE(is(pixel(p, p.area.px(x), p.area.py(0.5)), c)) << "x = " << x;
    EXPECT_FALSE(is(pixel(p, p.area.px(x), p.area.py(0.6)), c)) << "x = " << x;
    EXPECT_FALSE(is(pixel(p, p.area.px(x), p.area.py(0.4)), c)) << "x = " << x;
  }
  // The y range asked for is the box's.
  EXPECT_NEAR(p.area.py(1), p.area.top, 1e-9);
  EXPECT_NEAR(p.area.py(0), p.area.bottom, 1e-9);
}

TEST(Plot, ALogAxisPutsDecadesAtEqualDistances) {
  PlotOptions o = unit_range();
  o.log_x = true;
  o.markers = true;
  Plot p = draw_plot({{"", {0.1, 1, 10}, {0.2, 0.5, 0.8}, {}}}, o);
  EXPECT_NEAR(p.area.px(1) - p.area.px(0.1), p.area.px(10) - p.area.px(1), 1e-9);
  EXPECT_TRUE(is(pixel(p, p.area.px(1), p.area.py(0.5)), plot_colour(0)));
  o.log_x = true;
  try {
    draw_plot({{"rods", {0, 1}, {0.2, 0.5}, {}}}, o);
    FAIL() << "x = 0 on a log axis was drawn";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("logarithmic"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rods"), std::string::npos) << e.what();
  }
}

TEST(Plot, AnErrorBarReachesExactlyItsHalfLength) {
  Plot p = draw_plot({{"", {0, 1, 2}, {0.5, 0.5, 0.5}, {0, 0.2, 0}}}, unit_range());
  const double x = p.area.px(1);
  EXPECT_TRUE(is(pixel(p, x, p.area.py(0.68)), plot_colour(0)));
  EXPECT_TRUE(is(pixel(p, x, p.area.py(0.32)), plot_colour(0)));
  EXPECT_FALSE(is(pixel(p, x, p.area.py(0.78)), plot_colour(0)));
  EXPECT_FALSE(is(pixel(p, p.area.px(2), p.area.py(0.68)), plot_colour(0)));  // no bar where err = 0
}

TEST(Plot, CurvesAreClippedToTheBoxAndGetTheirOwnColours) {
  Plot p = draw_plot({{"", {0, 1}, {0.25, 0.25}, {}}, {"", {0, 0.5, 1}, {0.75, 3, 0.75}, {}}}, unit_range());  // no legend over them
  EXPECT_TRUE(is(pixel(p, p.area.px(0.5), p.area.py(0.25)), plot_colour(0)));
  EXPECT_FALSE(is(plot_colour(0), plot_colour(1)));
  int above = 0;  // curve b leaves the box at the top; nothing of it shows above
  for (int y = 0; y < p.area.top - 2; ++y)
    for (int x = p.area.left; x < p.area.right; ++x) above += is(Canvas{p.image}.at(x, y), plot_colour(1));
  EXPECT_EQ(above, 0);
  EXPECT_TRUE(is(pixel(p, p.area.px(0.15 / 2.25 * 0.5), p.area.py(0.9)), plot_colour(1)));  // on its way out
}

TEST(Plot, BadInputIsRefusedByName) {
  auto message = [](const std::vector<PlotSeries>& s, const PlotOptions& o) {
    try {
      draw_plot(s, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(drawn)");
  };
  EXPECT_NE(message({}, {}).find("nothing to plot"), std::string::npos);
  EXPECT_NE(message({{"", {NAN}, {1}, {}}}, {}).find("nothing to plot"), std::string::npos);
  PlotOptions small;
  small.width = 100;
  EXPECT_NE(message({{"", {0}, {1}, {}}}, small).find("width"), std::string::npos);
  PlotOptions flipped;
  flipped.y_min = 1, flipped.y_max = 0;
  EXPECT_NE(message({{"", {0}, {1}, {}}}, flipped).find("y range"), std::string::npos);
  EXPECT_NE(message({{"c", {0, 1}, {1}, {}}}, {}).find("different lengths"), std::string::npos);
  // One finite point is drawn (its range widened), a NaN in between leaves a gap.
  EXPECT_EQ(message({{"", {1}, {1}, {}}}, {}), "(drawn)");
  EXPECT_EQ(message({{"", {0, 1, 2}, {1, NAN, 2}, {}}}, {}), "(drawn)");
}

}  // namespace
}  // namespace magalign
