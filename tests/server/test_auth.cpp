#include "auth.hpp"

#include <set>

#include <gtest/gtest.h>

#include "rate_limiter.hpp"

namespace magalign {
namespace {

TEST(Sha256, KnownAnswers) {
  // FIPS 180-2 appendix B.1 and B.2, and the empty message.
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Tokens, AreRandomParseBackAndMatchOnlyTheirSecret) {
  std::set<std::string> seen;
  for (int i = 0; i < 20; ++i) {
    const NewToken t = make_token();
    EXPECT_TRUE(seen.insert(t.text).second) << "a repeated token";
    const auto parts = parse_token(t.text);
    ASSERT_TRUE(parts) << t.text;
    EXPECT_EQ(parts->id, t.stored.id);
    EXPECT_TRUE(token_matches(t.stored, parts->secret));
    EXPECT_EQ(t.text.find(t.stored.hash), std::string::npos) << "the stored hash is not the secret";
    std::string wrong = parts->secret;
    wrong[10] = wrong[10] == '0' ? '1' : '0';
    EXPECT_FALSE(token_matches(t.stored, wrong));
  }
  const NewToken a = make_token(), b = make_token();
  EXPECT_NE(a.stored.salt, b.stored.salt);
  EXPECT_FALSE(token_matches(a.stored, parse_token(b.text)->secret));
}

TEST(Tokens, MalformedOnesDoNotParse) {
  const std::string good = make_token().text;
  for (const std::string& bad : {std::string(), std::string("mag_"), good.substr(1), good + "0", "xag" + good.substr(3),
                                good.substr(0, 20) + "-" + good.substr(21), good.substr(0, 30) + "G" + good.substr(31)})
    EXPECT_FALSE(parse_token(bad)) << bad;
}

TEST(UserNames, AreShortLowercaseWords) {
  for (const char* ok : {"alice", "b", "lab-1", "j.doe", "x_2", "0day"}) EXPECT_TRUE(is_valid_user_name(ok)) << ok;
  for (const char* bad : {"", "Alice", "-a", ".a", "a b", "a/b", "é", "abcdefghijklmnopqrstuvwxyz0123456"})
    EXPECT_FALSE(is_valid_user_name(bad)) << bad;
}

TEST(RateLimiter, BurstOfTwoSecondsThenTheRateWithRetryAfter) {
  RateLimiter limiter(5);
  const auto t0 = RateLimiter::Clock::now();
  for (int i = 0; i < 10; ++i) EXPECT_EQ(limiter.admit("a", t0), 0) << i;
  const double wait = limiter.admit("a", t0);
  EXPECT_NEAR(wait, 0.2, 1e-9) << "one request per 1/5 s";
  EXPECT_EQ(limiter.admit("b", t0), 0) << "another client has its own bucket";
  EXPECT_EQ(limiter.admit("a", t0 + std::chrono::milliseconds(201)), 0);
  EXPECT_GT(limiter.admit("a", t0 + std::chrono::milliseconds(202)), 0);
  EXPECT_EQ(limiter.admit("a", t0 + std::chrono::seconds(60)), 0) << "refilled";
}

}  // namespace
}  // namespace magalign
