// The C API's common machinery: status strings, version, per-thread errors and the error callback,
// NULL and bad arguments, struct_size handling of options and results, reference counting,
// contexts' threads and log routing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "capi_test_support.hpp"

namespace unfurl::capi_test {
namespace {

TEST(CApiStatus, EveryStatusHasItsOwnStringAndUnknownValuesSaySo) {
  std::set<std::string> names;
  for (unfurl_status_t s = UNFURL_STATUS_OK; s <= UNFURL_STATUS_UNSUPPORTED; ++s) {
    const std::string name = unfurl_status_string(s);
    EXPECT_NE(name, "unknown status") << s;
    EXPECT_FALSE(name.empty()) << s;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), std::size_t(UNFURL_STATUS_UNSUPPORTED + 1));
  EXPECT_STREQ(unfurl_status_string(UNFURL_STATUS_OK), "ok");
  EXPECT_STREQ(unfurl_status_string(UNFURL_STATUS_CANCELLED), "cancelled");
  for (unfurl_status_t s : {-1, UNFURL_STATUS_UNSUPPORTED + 1, 1000, INT32_MAX, INT32_MIN}) {
    EXPECT_STREQ(unfurl_status_string(s), "unknown status") << s;
  }
  EXPECT_EQ(sizeof(unfurl_status_t), 4u);
}

TEST(CApiVersion, RunTimeVersionMatchesTheHeader) {
  int32_t major = -1, minor = -1, patch = -1;
  const std::string version = unfurl_version(&major, &minor, &patch);
  EXPECT_EQ(major, UNFURL_VERSION_MAJOR);
  EXPECT_EQ(minor, UNFURL_VERSION_MINOR);
  EXPECT_EQ(patch, UNFURL_VERSION_PATCH);
  EXPECT_EQ(version, std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch));
  EXPECT_STREQ(unfurl_version(nullptr, nullptr, nullptr), version.c_str());
}

TEST(CApiErrors, NullHandlesAndOutPointersAreInvalidArgumentsWithAMessage) {
  const Context ctx = makeContext(1);
  size_t count = 0;
  float value = 0.0f;
  const double point[3] = {0, 0, 0};
  unfurl_uvmap_t* uv = nullptr;
  unfurl_mesh_t* mesh = nullptr;
  expectFailure(outcome(nullptr, [&] { return unfurl_context_create(nullptr, nullptr); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_context_create", "out is NULL"});
  expectFailure(outcome(nullptr, [&] { return unfurl_mesh_get_counts(nullptr, &count, &count); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_mesh_get_counts", "mesh is NULL"});
  expectFailure(outcome(nullptr, [&] { return unfurl_volume_sample(nullptr, nullptr, 1, point, &value); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_volume_sample", "volume is NULL"});
  expectFailure(outcome(nullptr, [&] { return unfurl_flatten(nullptr, nullptr, &uv); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"unfurl_flatten", "mesh is NULL"});
  EXPECT_EQ(uv, nullptr);
  expectFailure(
      outcome(nullptr,
              [&] { return unfurl_render_region(nullptr, nullptr, nullptr, nullptr, &value, 1, nullptr, nullptr); }),
      UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_render_region", "is NULL"});
  expectFailure(outcome(nullptr, [&] { return unfurl_mesh_load(nullptr, "a.obj", nullptr, &mesh); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_mesh_load", "ctx is NULL"});
  // With a live context the failure is recorded for that context.
  expectFailure(outcome(ctx.get(), [&] { return unfurl_mesh_load(ctx.get(), nullptr, nullptr, &mesh); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_mesh_load: path is NULL"});
  EXPECT_EQ(unfurl_last_status(ctx.get()), UNFURL_STATUS_INVALID_ARGUMENT);
  // A wrong kind of handle is caught too (a volume passed as a mesh through a cast); it has no usable
  // context, so the failure is recorded under NULL.
  const Volume volume = apiVolume(ctx.get(), 2, 2, 2, [](int, int, int) { return 1.0; });
  expectFailure(outcome(nullptr,
                        [&] {
                          return unfurl_mesh_get_counts(reinterpret_cast<const unfurl_mesh_t*>(volume.get()), &count,
                                                        nullptr);
                        }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"not a live mesh handle"});
}

TEST(CApiErrors, BadEnumsAndFlagsNameTheField) {
  unfurl_context_options_t o;
  ASSERT_EQ(unfurl_context_options_init(&o, sizeof o), UNFURL_STATUS_OK);
  o.log_level = 9;
  unfurl_context_t* ctx = nullptr;
  expectFailure(outcome(nullptr, [&] { return unfurl_context_create(&o, &ctx); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"log_level is 9"});
  EXPECT_EQ(ctx, nullptr);
  const Context c = makeContext(1);
  const Mesh mesh = apiMesh(c.get(), test::makeGrid(2, 2));
  unfurl_flatten_options_t f;
  unfurl_flatten_options_init(&f, sizeof f);
  f.method = 42;
  unfurl_uvmap_t* uv = nullptr;
  expectFailure(outcome(c.get(), [&] { return unfurl_flatten(mesh.get(), &f, &uv); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"method is 42"});
  unfurl_flatten_options_init(&f, sizeof f);
  f.fill_holes = 2;
  expectFailure(outcome(c.get(), [&] { return unfurl_flatten(mesh.get(), &f, &uv); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"fill_holes is 2"});
}

TEST(CApiErrors, LastErrorIsPerThreadAndTheCallbackRunsOnTheFailingThread) {
  struct Seen {
    std::thread::id thread;
    unfurl_status_t status = UNFURL_STATUS_OK;
    std::string message;
  } seen;
  const Context ctx = makeContext(1);
  ASSERT_EQ(unfurl_context_set_error_callback(
                ctx.get(),
                [](void* user, unfurl_status_t status, const char* message) {
                  auto* s = static_cast<Seen*>(user);
                  s->thread = std::this_thread::get_id();
                  s->status = status;
                  s->message = message;
                },
                &seen),
            UNFURL_STATUS_OK);
  EXPECT_STREQ(unfurl_last_error(ctx.get()), "");
  std::string otherMessage, otherSeesMine;
  std::thread::id otherId;
  std::thread other([&] {
    otherId = std::this_thread::get_id();
    unfurl_mesh_t* mesh = nullptr;
    unfurl_mesh_load(ctx.get(), "/nonexistent/unfurl-capi/a.obj", nullptr, &mesh);
    otherMessage = unfurl_last_error(ctx.get());
  });
  other.join();
  EXPECT_NE(otherMessage.find("/nonexistent/unfurl-capi/a.obj"), std::string::npos) << otherMessage;
  EXPECT_EQ(seen.thread, otherId);
  EXPECT_EQ(seen.status, UNFURL_STATUS_IO);
  EXPECT_EQ(seen.message, otherMessage);
  // This thread has no failure recorded for the context.
  EXPECT_STREQ(unfurl_last_error(ctx.get()), "");
  EXPECT_EQ(unfurl_last_status(ctx.get()), UNFURL_STATUS_OK);
  unfurl_mesh_t* mesh = nullptr;
  EXPECT_EQ(unfurl_mesh_create(ctx.get(), 1, nullptr, 0, nullptr, nullptr, &mesh), UNFURL_STATUS_INVALID_ARGUMENT);
  EXPECT_EQ(seen.thread, std::this_thread::get_id());
  EXPECT_NE(std::string(unfurl_last_error(ctx.get())).find("positions is NULL"), std::string::npos);
  // Successful calls leave the message alone.
  size_t n = 0;
  const Mesh grid = apiMesh(ctx.get(), test::makeGrid(1, 1));
  EXPECT_EQ(unfurl_mesh_get_counts(grid.get(), &n, nullptr), UNFURL_STATUS_OK);
  EXPECT_NE(std::string(unfurl_last_error(ctx.get())).find("positions is NULL"), std::string::npos);
}

TEST(CApiStructs, OptionsInitRefusesNullAndImpossibleSizes) {
  unfurl_render_options_t o;
  EXPECT_EQ(unfurl_render_options_init(nullptr, sizeof o), UNFURL_STATUS_INVALID_ARGUMENT);
  EXPECT_NE(std::string(unfurl_last_error(nullptr)).find("options is NULL"), std::string::npos);
  EXPECT_EQ(unfurl_render_options_init(&o, 2), UNFURL_STATUS_INVALID_ARGUMENT);
  EXPECT_NE(std::string(unfurl_last_error(nullptr)).find("struct_size 2"), std::string::npos);
  ASSERT_EQ(unfurl_render_options_init(&o, sizeof o), UNFURL_STATUS_OK);
  EXPECT_EQ(o.struct_size, sizeof o);
  EXPECT_EQ(o.method, UNFURL_RENDER_COMPOSITE);
  EXPECT_EQ(o.tile_size, 256);
  EXPECT_EQ(o.radius, 8.0);
  // A struct never initialized (struct_size 0) is refused where it is read.
  unfurl_context_options_t c{};
  unfurl_context_t* other = nullptr;
  expectFailure(outcome(nullptr, [&] { return unfurl_context_create(&c, &other); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"options.struct_size 0"});
}

TEST(CApiStructs, AnOlderSmallerOptionsStructIsReadOnlyUpToItsSize) {
  // A caller that knows only struct_size and threads: the bytes after them (here garbage) are not read.
  unfurl_context_options_t o;
  std::memset(&o, 0xab, sizeof o);
  o.struct_size = offsetof(unfurl_context_options_t, threads) + sizeof o.threads;
  o.threads = 1;
  unfurl_context_t* ctx = nullptr;
  ASSERT_EQ(unfurl_context_create(&o, &ctx), UNFURL_STATUS_OK) << unfurl_last_error(nullptr);
  const Context owned(ctx);
  int32_t threads = 0;
  ASSERT_EQ(unfurl_context_get_threads(ctx, &threads), UNFURL_STATUS_OK);
  EXPECT_EQ(threads, 1);
  // init of a smaller struct writes only its bytes.
  unsigned char bytes[64];
  std::memset(bytes, 0xcd, sizeof bytes);
  const std::size_t size = offsetof(unfurl_render_options_t, radius);
  ASSERT_EQ(unfurl_render_options_init(reinterpret_cast<unfurl_render_options_t*>(bytes), size), UNFURL_STATUS_OK);
  for (std::size_t i = size; i < sizeof bytes; ++i) ASSERT_EQ(bytes[i], 0xcd) << i;
}

TEST(CApiStructs, ANewerLargerStructIsAcceptedOnlyWithItsExtraBytesZero) {
  struct Newer {
    unfurl_context_options_t known;
    std::uint64_t newField;
  } newer;
  ASSERT_EQ(unfurl_context_options_init(&newer.known, sizeof newer), UNFURL_STATUS_OK);
  EXPECT_EQ(newer.known.struct_size, sizeof newer);
  EXPECT_EQ(newer.newField, 0u);  // init zeroes what it does not know
  newer.known.threads = 1;
  unfurl_context_t* ctx = nullptr;
  ASSERT_EQ(unfurl_context_create(&newer.known, &ctx), UNFURL_STATUS_OK) << unfurl_last_error(nullptr);
  unfurl_context_release(ctx);
  newer.newField = 7;
  ctx = nullptr;
  expectFailure(outcome(nullptr, [&] { return unfurl_context_create(&newer.known, &ctx); }), UNFURL_STATUS_UNSUPPORTED,
                {"sets fields beyond", "newer unfurl.h"});
  EXPECT_EQ(ctx, nullptr);
}

TEST(CApiStructs, ResultStructsAreWrittenOnlyUpToTheCallersSize) {
  const Context ctx = makeContext(1);
  const Volume volume = apiVolume(
      ctx.get(), 3, 4, 5, [](int, int, int) { return 2.0; }, 7.5);
  unfurl_volume_info_t info;
  std::memset(&info, 0xee, sizeof info);
  info.struct_size = offsetof(unfurl_volume_info_t, dims);  // an older caller: only index_min
  ASSERT_EQ(unfurl_volume_get_info(volume.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.struct_size, offsetof(unfurl_volume_info_t, dims));
  EXPECT_EQ(info.index_min[0], 0);
  EXPECT_EQ(info.index_min[2], 0);
  const unsigned char* bytes = reinterpret_cast<const unsigned char*>(&info);
  for (std::size_t i = offsetof(unfurl_volume_info_t, dims); i < sizeof info; ++i) ASSERT_EQ(bytes[i], 0xee) << i;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_volume_get_info(volume.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.dims[0], 3);
  EXPECT_EQ(info.dims[2], 5);
  EXPECT_EQ(info.voxel_size_um, 7.5);
}

TEST(CApiHandles, ReferencesKeepHandlesAliveAndReleaseAcceptsNull) {
  unfurl_context_release(nullptr);
  unfurl_mesh_release(nullptr);
  unfurl_volume_release(nullptr);
  unfurl_uvmap_release(nullptr);
  unfurl_phantom_release(nullptr);
  unfurl_merge_release(nullptr);
  unfurl_mesh_retain(nullptr);
  int errors = 0;
  unfurl_context_options_t o;
  unfurl_context_options_init(&o, sizeof o);
  o.threads = 1;
  o.error_callback = [](void* user, unfurl_status_t, const char*) { ++*static_cast<int*>(user); };
  o.error_user = &errors;
  unfurl_context_t* ctx = nullptr;
  ASSERT_EQ(unfurl_context_create(&o, &ctx), UNFURL_STATUS_OK);
  Mesh mesh = apiMesh(ctx, test::makeGrid(3, 2));
  unfurl_context_release(ctx);  // the mesh keeps its context alive
  unfurl_mesh_t* second = mesh.get();
  unfurl_mesh_retain(second);
  mesh.reset();  // one reference left
  size_t vertices = 0, faces = 0;
  ASSERT_EQ(unfurl_mesh_get_counts(second, &vertices, &faces), UNFURL_STATUS_OK);
  EXPECT_EQ(vertices, 12u);
  EXPECT_EQ(faces, 12u);
  unfurl_uvmap_t* uv = nullptr;
  EXPECT_EQ(unfurl_uvmap_create(second, nullptr, &uv), UNFURL_STATUS_INVALID_ARGUMENT);
  EXPECT_EQ(errors, 1);  // reported through the (released by the caller, still alive) context
  unfurl_mesh_release(second);
}

TEST(CApiContext, ThreadsAreTheRequestedCount) {
  for (int n : {1, 2, 3}) {
    const Context ctx = makeContext(n);
    int32_t threads = 0;
    ASSERT_EQ(unfurl_context_get_threads(ctx.get(), &threads), UNFURL_STATUS_OK);
    EXPECT_EQ(threads, n);
  }
  const Context all = makeContext(0);
  int32_t threads = 0;
  ASSERT_EQ(unfurl_context_get_threads(all.get(), &threads), UNFURL_STATUS_OK);
  EXPECT_GE(threads, 1);
  EXPECT_LE(threads, int32_t(std::max(1u, std::thread::hardware_concurrency())));
  unfurl_context_options_t o;
  unfurl_context_options_init(&o, sizeof o);
  o.threads = -1;
  unfurl_context_t* ctx = nullptr;
  expectFailure(outcome(nullptr, [&] { return unfurl_context_create(&o, &ctx); }), UNFURL_STATUS_INVALID_ARGUMENT,
                {"threads is -1"});
}

/// Sends the context's messages at `level` and above to `messages` (level, text).
unfurl_status_t collectLog(const Context& ctx, std::vector<std::pair<int, std::string>>& messages, int32_t level) {
  return unfurl_context_set_log_callback(
      ctx.get(),
      [](void* user, int32_t level, const char* message) {
        static_cast<std::vector<std::pair<int, std::string>>*>(user)->push_back({level, message});
      },
      &messages, level);
}

TEST(CApiContext, WarningsOfACallGoToTheLogCallbackAtItsLevel) {
  test::TempDir dir;
  test::writeFile(dir / "odd.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nfrobnicate 1 2\nf 1 2 3\n");
  std::vector<std::pair<int, std::string>> messages;
  const Context ctx = makeContext(1);
  ASSERT_EQ(collectLog(ctx, messages, UNFURL_LOG_WARNING), UNFURL_STATUS_OK);
  unfurl_mesh_t* mesh = nullptr;
  ASSERT_EQ(unfurl_mesh_load(ctx.get(), (dir / "odd.obj").c_str(), nullptr, &mesh), UNFURL_STATUS_OK);
  unfurl_mesh_release(mesh);
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_EQ(messages[0].first, UNFURL_LOG_WARNING);
  EXPECT_NE(messages[0].second.find("odd.obj"), std::string::npos) << messages[0].second;
  EXPECT_NE(messages[0].second.find("frobnicate"), std::string::npos) << messages[0].second;
  // Above the warning's level nothing arrives.
  ASSERT_EQ(collectLog(ctx, messages, UNFURL_LOG_ERROR), UNFURL_STATUS_OK);
  ASSERT_EQ(unfurl_mesh_load(ctx.get(), (dir / "odd.obj").c_str(), nullptr, &mesh), UNFURL_STATUS_OK);
  unfurl_mesh_release(mesh);
  EXPECT_EQ(messages.size(), 1u);
}

}  // namespace
}  // namespace unfurl::capi_test
