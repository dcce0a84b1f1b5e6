// A test fixture with an in-process wingmand server on a free loopback port and a client of it;
// a fixture that needs other server options overrides Options().
#ifndef WINGMAN_TESTS_SERVICE_IN_PROCESS_SERVER_H_
#define WINGMAN_TESTS_SERVICE_IN_PROCESS_SERVER_H_

#include <memory>

#include <gtest/gtest.h>

#include "client/client.h"
#include "service/daemon/log.h"
#include "service/daemon/server.h"

namespace wingman::testing {

class InProcessServerTest : public ::testing::Test {
 protected:
  virtual daemon::ServerOptions Options() const { return {}; }

  void SetUp() override {
    daemon::SetLogLevel(daemon::LogLevel::kWarn);
    server_ = std::make_unique<daemon::Server>(Options());
    ASSERT_TRUE(server_->Start("127.0.0.1:0").ok());
    ClientOptions co;
    co.address = server_->address();
    auto c = Client::Connect(co);
    ASSERT_TRUE(c.ok());
    client_ = *std::move(c);
  }
  void TearDown() override {
    client_.reset();
    server_->Shutdown();
  }

  std::unique_ptr<daemon::Server> server_;
  std::unique_ptr<Client> client_;
};

}  // namespace wingman::testing

#endif  // WINGMAN_TESTS_SERVICE_IN_PROCESS_SERVER_H_
