// wingmand's gRPC server (server.h).
#include "service/daemon/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_builder.h>

#include "absl/strings/str_cat.h"
#include "service/daemon/log.h"

namespace wingman::daemon {

constexpr char kServiceName[] = "wingman.v1.Wingman";

Server::Server(ServerOptions options) : options_(options), service_(options.service) {}

Server::~Server() { Shutdown(); }

absl::Status Server::Start(const std::string& address) {
  if (server_ != nullptr) return absl::FailedPreconditionError("server already started");
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(address, grpc::InsecureServerCredentials(), &port_);
  builder.SetMaxReceiveMessageSize(options_.max_message_bytes);
  builder.SetMaxSendMessageSize(options_.max_message_bytes);
  builder.RegisterService(&service_);
  server_ = builder.BuildAndStart();
  const bool unix_socket = address.rfind("unix:", 0) == 0;
  if (server_ == nullptr || (port_ == 0 && !unix_socket)) {
    server_.reset();
    return absl::UnavailableError(absl::StrCat("cannot listen on '", address, "'"));
  }
  if (unix_socket) {
    address_ = address;
  } else {
    const size_t colon = address.rfind(':');
    address_ = absl::StrCat(address.substr(0, colon), ":", port_);
  }
  server_->GetHealthCheckService()->SetServingStatus(kServiceName, true);
  Log(LogLevel::kInfo, "listening",
      {{"address", address_},
       {"max_sessions", absl::StrCat(options_.service.max_sessions)},
       {"max_frame_pixels", absl::StrCat(options_.service.max_frame_pixels)},
       {"max_message_bytes", absl::StrCat(options_.max_message_bytes)},
       {"backend", options_.service.backend}});
  return absl::OkStatus();
}

void Server::Shutdown() {
  if (server_ == nullptr || stopped_) return;
  stopped_ = true;
  Log(LogLevel::kInfo, "shutdown_begin", {{"sessions", absl::StrCat(service_.session_count())}});
  server_->GetHealthCheckService()->SetServingStatus(false);
  service_.Drain(options_.drain_timeout);
  service_.CloseAll();
  server_->Shutdown(std::chrono::system_clock::now() + options_.drain_timeout);
  server_->Wait();
  Log(LogLevel::kInfo, "shutdown_done");
}

void Server::Wait() {
  if (server_ != nullptr) server_->Wait();
}

}  // namespace wingman::daemon
