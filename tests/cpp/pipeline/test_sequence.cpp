// test_sequence.cpp: frame ranges and frame-numbered output paths (toonkit/sequence.h).
#include "toonkit/sequence.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <climits>

using namespace toonkit;
using toonkit::test_support::error_of;

TEST(Sequence, test01_ranges_single_frames_and_steps) {
    EXPECT_EQ(parse_frame_range("7", "--frames").frames(), std::vector<int>({7}));
    EXPECT_EQ(parse_frame_range("1-4", "--frames").frames(), std::vector<int>({1, 2, 3, 4}));
    EXPECT_EQ(parse_frame_range("1-10:4", "--frames").frames(), std::vector<int>({1, 5, 9}));
    EXPECT_EQ(parse_frame_range("0-0", "--frames").frames(), std::vector<int>({0}));
    EXPECT_EQ(parse_frame_range("1-240:2", "--frames").size(), 120u);
    const FrameRange top = parse_frame_range(std::to_string(INT_MAX - 1) + "-" + std::to_string(INT_MAX) + ":5", "f");
    EXPECT_EQ(top.frames(), std::vector<int>({INT_MAX - 1}));  // no wrap past the largest frame
}

TEST(Sequence, test02_bad_ranges_say_what_is_wrong_and_what_is_expected) {
    const std::string expected = " (expected N, A-B or A-B:STEP, e.g. 1-240:2)";
    EXPECT_EQ(error_of([] { parse_frame_range("10-1", "--frames"); }), "--frames: '10-1' ends before it starts" + expected);
    EXPECT_EQ(error_of([] { parse_frame_range("1-10:0", "--frames"); }),
              "--frames: '1-10:0' has a step that is not a whole number from 1 up" + expected);
    EXPECT_EQ(error_of([] { parse_frame_range("a", "--frames"); }), "--frames: 'a' is not a frame number from 0 up" + expected);
    EXPECT_EQ(error_of([] { parse_frame_range("-3", "--frames"); }),
              "--frames: '-3' has a frame that is not a whole number from 0 up" + expected);
    EXPECT_EQ(error_of([] { parse_frame_range("", "--frame"); }), "--frame: '' is not a frame number from 0 up" + expected);
    EXPECT_EQ(error_of([] { parse_frame_range("1-99999999999", "--frames"); }),
              "--frames: '1-99999999999' has a frame that is not a whole number from 0 up" + expected);
}

TEST(Sequence, test03_the_last_run_of_hashes_is_the_zero_padded_frame) {
    EXPECT_EQ(frame_path("out/f_####.png", 7), "out/f_0007.png");
    EXPECT_EQ(frame_path("out/f_#.png", 123), "out/f_123.png");  // longer than the run: written whole
    EXPECT_EQ(frame_path("shot#1/f_###.exr", 42), "shot#1/f_042.exr");
    EXPECT_EQ(frame_path("plain.png", 3), "plain.png");
    EXPECT_TRUE(has_frame_number("a_##.png"));
    EXPECT_FALSE(has_frame_number("a.png"));
}
