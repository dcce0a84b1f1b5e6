// wingmand's gRPC server: the wingman.v1.Wingman service plus the standard grpc.health.v1
// health service and server reflection, with the daemon's limits. Runs in wingmand and,
// in-process, in tests:
//
//   wingman::daemon::Server server({});
//   if (absl::Status s = server.Start("127.0.0.1:0"); !s.ok()) ...
//   ... connect to server.address() ...
//   server.Shutdown();
#ifndef WINGMAN_SERVICE_DAEMON_SERVER_H_
#define WINGMAN_SERVICE_DAEMON_SERVER_H_

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/server.h>

#include "absl/status/status.h"
#include "service/daemon/service.h"

namespace wingman::daemon {

// The fixed default listen address of wingmand (loopback only).
inline constexpr char kDefaultListenAddress[] = "127.0.0.1:50151";

struct ServerOptions {
  ServiceOptions service;
  // Largest request/response message, bytes (gRPC's default of 4 MB is below a raw 1080p BGR
  // frame of 6.2 MB). Larger messages are refused with RESOURCE_EXHAUSTED.
  int max_message_bytes = 64 << 20;
  // How long Shutdown lets queued frames finish and in-flight calls end before cancelling them.
  std::chrono::milliseconds drain_timeout{2000};
};

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Listens on `address` ("host:port"; port 0 picks a free one) and starts serving.
  // UNAVAILABLE when the address cannot be bound; FAILED_PRECONDITION if already started.
  absl::Status Start(const std::string& address);
  // The port actually bound (after Start).
  int port() const { return port_; }
  // "host:port" with the bound port.
  const std::string& address() const { return address_; }

  // Drains and stops: health turns NOT_SERVING, new sessions and streams are refused, queued
  // frames are processed (up to drain_timeout), sessions close, in-flight calls end. Idempotent.
  void Shutdown();
  // Blocks until the server has shut down.
  void Wait();

  WingmanService& service() { return service_; }

 private:
  const ServerOptions options_;
  WingmanService service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::string address_;
  bool stopped_ = false;
};

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_SERVER_H_
