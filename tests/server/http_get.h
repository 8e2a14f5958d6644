// A minimal blocking HTTP/1.0 GET for tests (scraping /metrics, querying Prometheus's
// API) over loopback TCP. Returns the status code and body, or an error status.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace potamoi::testing {

struct HttpResponse {
  int status = 0;
  std::string headers, body;
};

inline absl::StatusOr<HttpResponse> HttpGet(int port, const std::string& path,
                                            const char* method = "GET",
                                            const char* ipv4_host = "127.0.0.1") {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return absl::InternalError("socket");
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, ipv4_host, &addr.sin_addr) != 1) {
    close(fd);
    return absl::InvalidArgumentError(absl::StrCat("not an IPv4 address: ", ipv4_host));
  }
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return absl::UnavailableError(absl::StrCat("connect to port ", port, ": ", strerror(errno)));
  }
  const std::string request =
      absl::StrCat(method, " ", path, " HTTP/1.0\r\nHost: ", ipv4_host, "\r\n\r\n");
  if (send(fd, request.data(), request.size(), 0) != static_cast<ssize_t>(request.size())) {
    close(fd);
    return absl::UnavailableError("send");
  }
  std::string raw;
  char buf[8192];
  while (true) {
    const ssize_t n = recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) break;
    raw.append(buf, static_cast<size_t>(n));
  }
  close(fd);
  const size_t sep = raw.find("\r\n\r\n");
  if (raw.rfind("HTTP/", 0) != 0 || sep == std::string::npos) {
    return absl::DataLossError(absl::StrCat("not an HTTP response: ", raw.substr(0, 80)));
  }
  HttpResponse r;
  const size_t sp = raw.find(' ');
  if (!absl::SimpleAtoi(raw.substr(sp + 1, 3), &r.status)) return absl::DataLossError("status");
  r.headers = raw.substr(0, sep);
  r.body = raw.substr(sep + 4);
  return r;
}

}  // namespace potamoi::testing
