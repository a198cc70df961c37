#include "gpu_environment.h"

#include <map>
#include <memory>

namespace {

kiln::SessionOptions validating() {
  kiln::SessionOptions options;
  options.device.validation = true;
  options.log.level = kiln::Verbosity::Quiet;
  return options;
}

std::unique_ptr<kiln::Session> session;
std::map<std::uint64_t, std::unique_ptr<kiln::Session>> banded;  // by band size

void expect_silent(kiln::Session& s) {
  auto messages = s.gpu().validation_messages();
  EXPECT_TRUE(messages.empty()) << messages.size()
                                << " validation messages; first: " << (messages.empty() ? "" : messages.front());
}

// Checks after every test that the validation layer stayed silent.
class ValidationListener : public testing::EmptyTestEventListener {
  void OnTestEnd(const testing::TestInfo&) override {
    if (session) expect_silent(*session);
    for (auto& [bytes, s] : banded) expect_silent(*s);
  }
};

}  // namespace

kiln::Session& test_session() { return *session; }

kiln::Session& banded_session(std::uint64_t band_bytes) {
  auto& s = banded[band_bytes];
  if (!s) {
    kiln::SessionOptions options = validating();
    options.device.band_bytes = band_bytes;
    s = std::make_unique<kiln::Session>(options);
  }
  return *s;
}

kiln::io::Image bake_noise_flags(const std::vector<std::pair<std::string, std::string>>& flags) {
  kiln::job::Job job = kiln::oneshot_job("noise", flags, "unused.exr");
  return test_session().compute(job, "noise");
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  session = std::make_unique<kiln::Session>(validating());
  testing::UnitTest::GetInstance()->listeners().Append(new ValidationListener);
  int rc = RUN_ALL_TESTS();
  banded.clear();
  session.reset();
  return rc;
}
