// TLS and mutual TLS with certificates made at test time by `openssl` (skipped when it
// is not installed): a throwaway CA, a server certificate for localhost/127.0.0.1 and a
// client certificate.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/service/grpc_server.h"
#include "tests/integration/server_harness.h"

namespace potamoi::testing {
namespace {

namespace fs = std::filesystem;

class Pki {
 public:
  // Whether openssl is there to make the certificates (CMake found it).
  static bool Available() {
    const char* openssl = std::getenv("POTAMOI_OPENSSL");
    return openssl != nullptr && *openssl != '\0';
  }
  // Empty when the certificates are made; else what openssl said (a broken script is a
  // failure, not a reason to skip: CI has openssl).
  std::string Make() {
    const char* openssl = std::getenv("POTAMOI_OPENSSL");
    dir_ = fs::path(::testing::TempDir()) / "potamoi-pki";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string o = openssl;
    const std::string key = " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
    const std::string script =
        "cd " + dir_.string() + " && " + o + " req -x509" + key +
        " -keyout ca.key -out ca.pem -days 1 -subj /CN=potamoi-test-ca && " + o + " req" + key +
        " -keyout server.key -out server.csr -subj /CN=localhost && " +
        "printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\\n' > san.ext && " + o +
        " x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem "
        "-days 1 -extfile san.ext && " +
        o + " req" + key + " -keyout client.key -out client.csr -subj /CN=potamoi-client && " + o +
        " x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out client.pem "
        "-days 1";
    if (std::system(("(" + script + ") > " + (dir_ / "openssl.log").string() + " 2>&1").c_str()) ==
        0) {
      return "";
    }
    std::ifstream log(dir_ / "openssl.log");
    return std::string(std::istreambuf_iterator<char>(log), {}) + "(openssl failed)";
  }
  std::string Path(const char* name) const { return (dir_ / name).string(); }
  std::string Read(const char* name) const { return *server::ReadPemFile(Path(name), name); }

 private:
  fs::path dir_;
};

std::shared_ptr<grpc::Channel> TlsChannel(const InProcessServer& s, const Pki& pki,
                                          bool client_cert) {
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = pki.Read("ca.pem");
  if (client_cert) {
    ssl.pem_private_key = pki.Read("client.key");
    ssl.pem_cert_chain = pki.Read("client.pem");
  }
  grpc::ChannelArguments args;
  args.SetSslTargetNameOverride("localhost");
  return grpc::CreateCustomChannel(s.address(), grpc::SslCredentials(ssl), args);
}

grpc::Status Ground(const std::shared_ptr<grpc::Channel>& channel) {
  auto stub = v1::Grounding::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GroundResponse resp;
  return stub->Ground(&ctx, RawRequest(), &resp);
}

TEST(ServerTls, ServesTlsClientsAndRefusesPlaintext) {
  if (!Pki::Available()) GTEST_SKIP() << "openssl not installed";
  Pki pki;
  ASSERT_EQ(pki.Make(), "");
  HarnessOptions o;
  o.config.tls_cert = pki.Path("server.pem");
  o.config.tls_key = pki.Path("server.key");
  InProcessServer s(o);
  grpc::Status tls = Ground(TlsChannel(s, pki, /*client_cert=*/false));
  EXPECT_TRUE(tls.ok()) << tls.error_message();
  EXPECT_FALSE(Ground(s.NewChannel()).ok()) << "plaintext must not get through";
}

TEST(ServerTls, MutualTlsRequiresAClientCertificate) {
  if (!Pki::Available()) GTEST_SKIP() << "openssl not installed";
  Pki pki;
  ASSERT_EQ(pki.Make(), "");
  HarnessOptions o;
  o.config.tls_cert = pki.Path("server.pem");
  o.config.tls_key = pki.Path("server.key");
  o.config.tls_client_ca = pki.Path("ca.pem");
  InProcessServer s(o);
  grpc::Status with_cert = Ground(TlsChannel(s, pki, /*client_cert=*/true));
  EXPECT_TRUE(with_cert.ok()) << with_cert.error_message();
  grpc::Status without = Ground(TlsChannel(s, pki, /*client_cert=*/false));
  EXPECT_EQ(without.error_code(), grpc::StatusCode::UNAVAILABLE) << without.error_message();
}

TEST(ServerTls, MissingCertificateFileIsReported) {
  ServerConfig c;
  c.listen = "127.0.0.1:0";
  c.tls_cert = "/nonexistent/server.pem";
  c.tls_key = "/nonexistent/server.key";
  auto started = server::StartGrpcServer(c, {});
  EXPECT_EQ(started.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(started.status().message()), ::testing::HasSubstr("--tls-cert"));
}

}  // namespace
}  // namespace potamoi::testing
