// The plot frame every latent picture and map is drawn through: latent
// coordinates to pixels (y up in latent space, down in the image), grid cells
// with cell (0, 0) at the bottom left, paths and markers where they belong.
#include "maps/pictures.h"

#include <gtest/gtest.h>

#include "base/error.h"

namespace posemap::maps {
namespace {

PlotFrame frame() {
  PlotFrame f;
  f.box = {-2.0, 2.0, 0.0, 1.0};
  f.left = 10;
  f.top = 20;
  f.width = 200;
  f.height = 100;
  return f;
}

TEST(PlotFrame, MapsTheBoxCornersToThePlotArea) {
  PlotFrame f = frame();
  EXPECT_TRUE(f.to_pixel({-2.0, 0.0}).isApprox(Eigen::Vector2d(10, 120)));   // bottom left
  EXPECT_TRUE(f.to_pixel({2.0, 1.0}).isApprox(Eigen::Vector2d(210, 20)));    // top right
  EXPECT_TRUE(f.to_pixel({0.0, 0.5}).isApprox(Eigen::Vector2d(110, 70)));    // centre
  EXPECT_TRUE(f.to_pixel({1.0, 0.75}).isApprox(Eigen::Vector2d(160, 45)));
}

TEST(PlotFrame, DrawsCellZeroAtTheBottomLeft) {
  PlotFrame f = frame();
  Image img(230, 140);
  const Rgb red{255, 0, 0}, green{0, 255, 0}, blue{0, 0, 255}, black{0, 0, 0};
  // 2×2 grid, index iy·G + ix: (0,0) red, (1,0) green, (0,1) blue, (1,1) black.
  f.draw_cells(img, 2, {red, green, blue, black});
  EXPECT_EQ(img.get(15, 115), red);     // bottom left of the plot area
  EXPECT_EQ(img.get(205, 115), green);  // bottom right
  EXPECT_EQ(img.get(15, 25), blue);     // top left
  EXPECT_EQ(img.get(205, 25), black);   // top right
  EXPECT_EQ(img.get(5, 5), (Rgb{255, 255, 255}));  // outside the plot area: untouched
  EXPECT_THROW(f.draw_cells(img, 3, {red, green}), Error);
}

TEST(PlotFrame, PathsAndMarkersLandAtTheirLatentPoints) {
  PlotFrame f = frame();
  Image img(230, 140);
  const Rgb red{255, 0, 0};
  Eigen::MatrixXd path(2, 2);
  path << -2.0, 0.5, 2.0, 0.5;  // a horizontal line through the middle
  f.draw_path(img, path, red, 2.0);
  EXPECT_EQ(img.get(110, 70), red);
  EXPECT_EQ(img.get(60, 70), red);
  EXPECT_EQ(img.get(110, 40), (Rgb{255, 255, 255}));  // far from the line

  Image m(230, 140);
  f.draw_marker(m, {1.0, 0.75}, red, 6.0);
  EXPECT_EQ(m.get(160, 45), red);  // the centre dot
  EXPECT_EQ(m.get(100, 100), (Rgb{255, 255, 255}));
}

}  // namespace
}  // namespace posemap::maps
