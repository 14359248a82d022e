// The real libgpiod library, no chip needed: opening chips that do not exist gives the
// named error, whether the name is a path, a name or a label. Runs on any Linux.
#include "hal/gpiod/libgpiod_chip_port.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <string>

#include "hal/gpiod/gpio_config.hpp"
#include "hal/gpiod/gpio_edge_source.hpp"
#include "hal/gpiod/gpio_errors.hpp"

namespace bodyschema::hal::gpiod {
namespace {

TEST(LibgpiodChipPort, ANonexistentChipIsNamedWhateverItsForm) {
  for (const char* chip : {"/dev/gpiochip977", "gpiochip977", "bodyschema-no-such-label", "977"}) {
    LibgpiodChipPort port;
    EXPECT_FALSE(port.open_chip(chip)) << chip;
    EXPECT_EQ(port.error().op, PortOp::open_chip) << chip;
    EXPECT_TRUE(port.error().error_number == ENOENT || port.error().error_number == ENODEV)
        << chip << ": errno " << port.error().error_number;
    char msg[512];
    describe_port_error(port.error(), chip, nullptr, msg, sizeof msg);
    EXPECT_EQ(std::string(msg).rfind(std::string("gpio chip '") + chip + "': no such chip", 0), 0U) << msg;
  }
}

TEST(LibgpiodChipPort, NotAGpioChipIsSaid) {
  LibgpiodChipPort port;
  EXPECT_FALSE(port.open_chip("/dev/null"));
  char msg[512];
  describe_port_error(port.error(), "/dev/null", nullptr, msg, sizeof msg);
  EXPECT_NE(port.error().error_number, 0);
  EXPECT_EQ(std::string(msg).rfind("gpio chip '/dev/null': ", 0), 0U) << msg;
  EXPECT_EQ(std::string(msg).find("no such chip"), std::string::npos) << msg;
}

TEST(LibgpiodChipPort, TheEdgeSourceOnTheRealLibraryReportsTheMissingChip) {
  GpioConfig c;
  std::string err;
  ASSERT_TRUE(parse_gpio_config("chip = \"gpiochip977\"\nsample_period_us = 1000\nlines = [0, 1]\n", "t.toml", c, err))
      << err;
  LibgpiodChipPort port;
  GpioEdgeSource source(port);
  EXPECT_FALSE(source.open(c));
  EXPECT_NE(std::string(source.last_error()).find("gpio chip 'gpiochip977': no such chip"), std::string::npos)
      << source.last_error();
}

}  // namespace
}  // namespace bodyschema::hal::gpiod
