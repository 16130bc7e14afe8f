// semvs-echo: the smallest managed service, for the harness's own tests.
// Serves rt/semvs/test/echo_request: value < 0 is refused (InputError), NaN is
// an internal error, otherwise it replies with magnification = 2 × value.
#include <cmath>

#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"

namespace {

class EchoService : public semvs::dds::ManagedService {
 public:
  EchoService() : ManagedService("echo") {}

 protected:
  semvs::Status OnConfigure(const YAML::Node&) override {
    using semvs::msg::ColumnCommand;
    using semvs::msg::ColumnReply;
    server_ = std::make_unique<semvs::dds::Server<ColumnCommand, ColumnReply>>(
        participant(), dispatcher(), "rt/semvs/test/echo", [](const ColumnCommand& req, ColumnReply* rep) {
          SEMVS_THROW_UNLESS(!(req.value() < 0), "value must be >= 0, got " << req.value());
          if (std::isnan(req.value())) throw std::runtime_error("cannot echo NaN");
          rep->state().magnification(2 * req.value());
        });
    return semvs::Status::Ok();
  }
  void OnShutdown() override { server_.reset(); }

 private:
  std::unique_ptr<semvs::dds::Server<semvs::msg::ColumnCommand, semvs::msg::ColumnReply>> server_;
};

}  // namespace

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "echo", "echo test service",
                                 [] { return std::make_unique<EchoService>(); });
}
