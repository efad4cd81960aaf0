#include "base/image.h"

#include <gtest/gtest.h>

#include "base/error.h"

using posemap::Image;
using posemap::Rgb;

TEST(Image, PngRoundTripKeepsEveryPixel) {
  Image img(37, 21, {10, 20, 30});
  img.fill_rect(3, 4, 10, 12, {200, 0, 0});
  img.set(36, 20, {1, 2, 3});
  Image back = posemap::decode_png(img.encode_png(), "mem");
  ASSERT_EQ(back.width(), 37);
  ASSERT_EQ(back.height(), 21);
  EXPECT_EQ(back.pixels(), img.pixels());
}

TEST(Image, TextDrawsInsideItsBox) {
  Image img(200, 40, {0, 0, 0});
  img.text(5, 5, "pose map", {255, 255, 255}, 2);
  int lit = 0, outside = 0;
  int w = Image::text_width("pose map", 2);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 200; ++x)
      if (img.get(x, y).r > 0) {
        ++lit;
        if (x < 5 || x > 5 + w || y < 5 || y > 5 + Image::text_height(2) + 4) ++outside;
      }
  EXPECT_GT(lit, 50);
  EXPECT_EQ(outside, 0);
}

TEST(Image, DrawingOutsideIsClipped) {
  Image img(10, 10);
  img.line(-50, -50, 60, 60, {0, 0, 0}, 3);
  img.disc(100, 100, 5, {0, 0, 0});
  EXPECT_EQ(img.get(5, 5), (Rgb{0, 0, 0}));
  EXPECT_EQ(img.get(9, 0), (Rgb{255, 255, 255}));
}

TEST(Image, BadSizeAndBadPngAreErrors) {
  EXPECT_THROW(Image(0, 5), posemap::Error);
  EXPECT_THROW(posemap::decode_png("not a png", "x.png"), posemap::Error);
}

TEST(Image, ViridisRunsDarkToBright) {
  Rgb lo = posemap::colormap_viridis(0), hi = posemap::colormap_viridis(1);
  EXPECT_LT(lo.r + lo.g + lo.b, hi.r + hi.g + hi.b);
  EXPECT_EQ(posemap::colormap_viridis(-3), lo);
}
