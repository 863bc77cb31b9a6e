// The HTTP model source against a real server on 127.0.0.1: serve-models' ModelServer for the
// protocol, and small hand-made servers for the ways a service can fail.
#include <httplib.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "offline/database/make_database.h"
#include "offline/sources/fetch.h"
#include "offline/sources/model_server.h"
#include "offline/sources/model_source.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

class ServedDatabase : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    MakeDatabaseOptions o;
    o.out = dir_->path() / "db";
    o.instances_per_class = 6;
    o.outliers_per_kind = 1;
    MakeDatabase(o, "test");
  }
  static void TearDownTestSuite() { delete dir_; }

  void Start(const std::string& token = "", int max_page = 24) {
    ModelServerOptions o;
    o.root = dir_->path() / "db";
    o.port = 0;
    o.token = token;
    o.max_page = max_page;
    server_ = std::make_unique<ModelServer>(o, LabelSet::Default());
    server_->Bind();
    thread_ = std::thread([this] { server_->Serve(); });
  }
  void TearDown() override {
    if (server_) server_->Stop();
    if (thread_.joinable()) thread_.join();
    unsetenv("PROTOFIND_TEST_TOKEN");
  }
  std::string Url() const { return "http://127.0.0.1:" + std::to_string(server_->port()); }
  std::unique_ptr<ModelSource> Client(const fs::path& cache = {}) {
    HttpSourceOptions h;
    h.base_url = Url();
    h.cache_dir = cache;
    h.token_env = "PROTOFIND_TEST_TOKEN";
    h.timeout_s = 5;
    return MakeHttpSource(h);
  }

  static testing::TempDir* dir_;
  std::unique_ptr<ModelServer> server_;
  std::thread thread_;
  testing::TempDir work_;
};
testing::TempDir* ServedDatabase::dir_ = nullptr;

std::vector<std::string> Uids(const std::vector<ModelRecord>& r) {
  std::vector<std::string> out;
  for (const auto& m : r) out.push_back(m.uid);
  return out;
}

TEST_F(ServedDatabase, SearchOverHttpEqualsTheFolder) {
  Start("", 5);  // small pages: the client must follow the cursors
  auto folder = MakeFolderSource(dir_->path() / "db", LabelSet::Default());
  const auto local = folder->Search("cup", 12);
  const auto remote = Client()->Search("cup", 12);
  ASSERT_EQ(remote.size(), 12u);
  EXPECT_EQ(Uids(remote), Uids(local));
  EXPECT_EQ(remote[0].name, local[0].name);
  EXPECT_EQ(remote[0].licence, local[0].licence);
  EXPECT_EQ(remote[0].tags, local[0].tags);
  EXPECT_TRUE(Client()->Search("giraffe", 12).empty()) << "nothing found is a result, not an error";
}

TEST_F(ServedDatabase, FetchWritesManifestAndSecondRunUsesTheCache) {
  Start();
  FetchOptions o;
  o.query = "plate";
  o.source = Url();
  o.out = work_ / "fetched";
  o.cache_dir = work_ / "cache";
  const FetchSummary first = FetchModels(o, "test");
  EXPECT_EQ(first.results, 12u);
  EXPECT_EQ(first.fetched, 12u);
  const std::size_t served = server_->files_served();
  EXPECT_EQ(served, 12u);
  const auto manifest = ReadModelManifest(first.manifest);
  EXPECT_EQ(manifest["label"], "plate");
  EXPECT_EQ(manifest["models"].size(), 12u);
  for (const auto& m : manifest["models"]) {
    EXPECT_TRUE(fs::exists(o.out / m["file"].get<std::string>()));
    EXPECT_EQ(m["sha256"].get<std::string>().size(), 64u);
    EXPECT_NE(m["licence"], "");
  }
  o.out = work_ / "again";
  const FetchSummary second = FetchModels(o, "test");
  EXPECT_EQ(second.fetched, 12u);
  EXPECT_EQ(server_->files_served(), served) << "the second run must not download again";
}

TEST_F(ServedDatabase, TokenIsRequiredWhenTheServerAsks) {
  Start("s3cret");
  try {
    Client()->Search("mug", 3);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kNetwork);
    EXPECT_NE(std::string(e.what()).find("401"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("PROTOFIND_TEST_TOKEN"), std::string::npos) << e.what();
  }
  setenv("PROTOFIND_TEST_TOKEN", "s3cret", 1);
  EXPECT_EQ(Client()->Search("mug", 3).size(), 3u);
}

TEST_F(ServedDatabase, UnknownModelIsAnHttpError) {
  Start();
  ModelRecord r;
  r.uid = "does-not-exist";
  try {
    Client()->Fetch(r, work_ / "x.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kNetwork);
    EXPECT_NE(std::string(e.what()).find("404"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(work_ / "x.obj"));
}

TEST(HttpSource, UnreachableServer) {
  // A port that was free a moment ago: bind, note it, close.
  int port = 0;
  {
    httplib::Server s;
    port = s.bind_to_any_port("127.0.0.1");
  }
  HttpSourceOptions h;
  h.base_url = "http://127.0.0.1:" + std::to_string(port);
  h.timeout_s = 2;
  try {
    MakeHttpSource(h)->Search("mug", 12);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kNetwork);
    EXPECT_NE(std::string(e.what()).find("no answer"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(h.base_url), std::string::npos) << e.what();
  }
  h.base_url = "ftp://example";
  EXPECT_THROW(MakeHttpSource(h), Error);
}

// A server that misbehaves in the ways real services do.
class BadServer : public ::testing::Test {
 protected:
  void SetUp() override {
    server_.Get("/v3/search", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("<html>502 Bad Gateway</html> {", "text/html");
    });
    server_.Get(R"(/v3/models/([a-z]+)/download)", [this](const httplib::Request& req, httplib::Response& res) {
      const std::string uid = req.matches[1];
      nlohmann::json doc = {{"source", {{"url", Url() + "/files/" + uid}, {"size", 1000}}}};
      if (uid == "wrongsha") doc["source"]["sha256"] = std::string(64, 'a');
      res.set_content(doc.dump(), "application/json");
    });
    server_.Get("/files/broken", [](const httplib::Request&, httplib::Response& res) {
      // Promises 1000 bytes, sends 100, then drops the connection.
      res.set_content_provider(1000, "application/octet-stream",
                               [](std::size_t offset, std::size_t, httplib::DataSink& sink) {
                                 if (offset > 0) return false;
                                 const std::string part(100, 'v');
                                 sink.write(part.data(), part.size());
                                 return true;
                               });
    });
    server_.Get("/files/wrongsha", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(std::string(1000, 'x'), "application/octet-stream");
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  void TearDown() override {
    server_.stop();
    thread_.join();
  }
  std::string Url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  std::unique_ptr<ModelSource> Client() {
    HttpSourceOptions h;
    h.base_url = Url();
    h.timeout_s = 3;
    return MakeHttpSource(h);
  }
  void ExpectNoFiles(const fs::path& dir) {
    for (const auto& e : fs::recursive_directory_iterator(dir)) ADD_FAILURE() << "left behind: " << e.path();
  }
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
  testing::TempDir work_;
};

TEST_F(BadServer, MalformedJson) {
  try {
    Client()->Search("mug", 12);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kNetwork);
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos) << e.what();
  }
}

TEST_F(BadServer, DownloadThatBreaksOffLeavesNothing) {
  ModelRecord r;
  r.uid = "broken";
  try {
    Client()->Fetch(r, work_ / "model.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kNetwork);
    EXPECT_NE(std::string(e.what()).find("broke off"), std::string::npos) << e.what();
  }
  ExpectNoFiles(work_.path());
}

TEST_F(BadServer, WrongChecksumLeavesNothing) {
  ModelRecord r;
  r.uid = "wrongsha";
  try {
    Client()->Fetch(r, work_ / "model.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("SHA-256"), std::string::npos) << e.what();
  }
  ExpectNoFiles(work_.path());
}

}  // namespace
}  // namespace protofind
