#include "gpu_environment.h"

#include <memory>

namespace {

std::unique_ptr<kiln::Session> session;

// Checks after every test that the validation layer stayed silent.
class ValidationListener : public testing::EmptyTestEventListener {
  void OnTestEnd(const testing::TestInfo&) override {
    if (!session) return;
    auto messages = session->gpu().validation_messages();
    EXPECT_TRUE(messages.empty()) << messages.size()
                                  << " validation messages; first: " << (messages.empty() ? "" : messages.front());
  }
};

}  // namespace

kiln::Session& test_session() { return *session; }

kiln::io::Image bake_noise_flags(const std::vector<std::pair<std::string, std::string>>& flags) {
  kiln::job::Job job = kiln::oneshot_job("noise", flags, "unused.exr");
  return test_session().compute(job, "noise");
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  kiln::SessionOptions options;
  options.device.validation = true;
  options.log.level = kiln::Verbosity::Quiet;
  session = std::make_unique<kiln::Session>(options);
  testing::UnitTest::GetInstance()->listeners().Append(new ValidationListener);
  int rc = RUN_ALL_TESTS();
  session.reset();
  return rc;
}
