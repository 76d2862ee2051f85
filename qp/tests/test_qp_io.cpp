// The JSON-lines QP format: exact round trip, the optional and unknown keys, null bounds, and
// error messages that name the file, the line and the key.
#include <fmpc/qp/qp_io.hpp>

#include "qp_oracle.hpp"

#include <gtest/gtest.h>

#include <sstream>

namespace fmpc::qp::test {
namespace {

QpRecord sample(std::mt19937_64& rng, int n, int m) {
  const Problem p = random_problem(n, m, 1e3, rng);
  QpRecord r;
  r.H = p.H;
  r.f = p.f;
  r.lb = p.lb;
  r.ub = p.ub;
  r.A = p.A;
  r.b = p.b;
  return r;
}

void expect_same(const QpRecord& a, const QpRecord& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.agent, b.agent);
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.status, b.status);
  EXPECT_TRUE(a.H == b.H);  // bit-exact: doubles are written with round-trip precision
  EXPECT_TRUE(a.f == b.f);
  EXPECT_TRUE(a.lb == b.lb);
  EXPECT_TRUE(a.ub == b.ub);
  ASSERT_EQ(a.A.rows(), b.A.rows());
  ASSERT_EQ(a.A.cols(), b.A.cols());
  EXPECT_TRUE(a.A == b.A);
  EXPECT_TRUE(a.b == b.b);
  ASSERT_EQ(a.x.has_value(), b.x.has_value());
  if (a.x) {
    EXPECT_TRUE(*a.x == *b.x);
  }
}

TEST(QpIo, RoundTripIsExact) {
  std::mt19937_64 rng(test_seed(29));
  std::stringstream file;
  std::vector<QpRecord> written;
  for (int t = 0; t < 30; ++t) {
    QpRecord r = sample(rng, 1 + t % 7, t % 5);  // includes m = 0 and infinite bounds
    if (t % 2) {
      r.agent = t % 3;
      r.step = t;
      r.status = "optimal";
      r.x = Eigen::VectorXd::Random(r.n());
    }
    if (t % 3 == 0) r.name = "qp number " + std::to_string(t) + " \"quoted\"";
    write_qp(file, r);
    written.push_back(r);
  }
  const std::vector<QpRecord> read = read_qp_stream(file, "memory");
  ASSERT_EQ(read.size(), written.size());
  for (size_t i = 0; i < read.size(); ++i) {
    SCOPED_TRACE(i);
    expect_same(read[i], written[i]);
  }
}

TEST(QpIo, RowMajorNullBoundsUnknownKeysAndOptionalFields) {
  const std::string line =
      R"({"n":2,"m":1,"H":[1,2,2,5],"f":[0.5,-1],"lb":[null,-1],"ub":[3,null],"A":[1,-2],"b":[4],)"
      R"("solver":"osqp","extra":{"nested":[1,2]},"name":"tiny"})";
  const QpRecord r = parse_qp_line(line, "f.jsonl", 1);
  EXPECT_EQ(r.name, std::optional<std::string>("tiny"));
  EXPECT_FALSE(r.agent);
  EXPECT_FALSE(r.step);
  EXPECT_FALSE(r.x);
  EXPECT_FALSE(r.status);
  EXPECT_EQ(r.H(0, 1), 2.0);
  EXPECT_EQ(r.H(1, 1), 5.0);
  EXPECT_EQ(r.A(0, 0), 1.0);
  EXPECT_EQ(r.A(0, 1), -2.0);
  EXPECT_EQ(r.lb(0), -kInf);
  EXPECT_EQ(r.lb(1), -1.0);
  EXPECT_EQ(r.ub(0), 3.0);
  EXPECT_EQ(r.ub(1), kInf);
  // A row-major 2 x 3 A.
  const QpRecord s = parse_qp_line(
      R"({"n":3,"m":2,"H":[1,0,0,0,1,0,0,0,1],"f":[0,0,0],"lb":[0,0,0],"ub":[1,1,1],"A":[1,2,3,4,5,6],"b":[1,2]})");
  EXPECT_EQ(s.A(0, 2), 3.0);
  EXPECT_EQ(s.A(1, 0), 4.0);
  // m = 0 without A and b.
  const QpRecord u = parse_qp_line(R"({"n":1,"m":0,"H":[2],"f":[1],"lb":[null],"ub":[null]})");
  EXPECT_EQ(u.m(), 0);
  EXPECT_EQ(u.A.rows(), 0);
  // Written infinite bounds come out as null.
  const std::string out = qp_to_json(r);
  EXPECT_NE(out.find(R"("lb":[null,-1.0])"), std::string::npos) << out;
  EXPECT_NE(out.find(R"("ub":[3.0,null])"), std::string::npos) << out;
}

std::string error_of(const std::string& text) {
  std::stringstream in(text);
  try {
    read_qp_stream(in, "dump.jsonl");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(QpIo, ErrorsNameFileLineAndKey) {
  const std::string good = R"({"n":1,"m":0,"H":[2],"f":[1],"lb":[0],"ub":[1]})";
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string e = error_of(good + "\n\n" + R"({"n":2,"m":0,"H":[1,0,0],"f":[1,1],"lb":[0,0],"ub":[1,1]})");
  EXPECT_TRUE(has(e, "dump.jsonl:3: key 'H'")) << e;
  EXPECT_TRUE(has(e, "expected 4 numbers")) << e;
  EXPECT_TRUE(has(e, "got 3")) << e;
  e = error_of(R"({"m":0,"H":[2],"f":[1],"lb":[0],"ub":[1]})");
  EXPECT_TRUE(has(e, "dump.jsonl:1: key 'n': missing")) << e;
  e = error_of(R"({"n":1.5,"m":0,"H":[2],"f":[1],"lb":[0],"ub":[1]})");
  EXPECT_TRUE(has(e, "key 'n': expected an integer")) << e;
  e = error_of(R"({"n":1,"m":0,"H":[2],"f":["a"],"lb":[0],"ub":[1]})");
  EXPECT_TRUE(has(e, "key 'f': element 0 is \"a\"")) << e;
  e = error_of(R"({"n":1,"m":0,"H":[null],"f":[1],"lb":[0],"ub":[1]})");
  EXPECT_TRUE(has(e, "key 'H': element 0 is null")) << e;
  e = error_of(R"({"n":1,"m":1,"H":[2],"f":[1],"lb":[0],"ub":[1],"A":[1]})");
  EXPECT_TRUE(has(e, "key 'b': missing")) << e;
  e = error_of(R"({"n":1,"m":1,"H":[2],"f":[1],"lb":[0],"ub":[1],"A":[1,2],"b":[0]})");
  EXPECT_TRUE(has(e, "key 'A': expected 1 numbers (m*n with m = 1, n = 1), got 2")) << e;
  e = error_of(R"({"n":0,"m":0,"H":[],"f":[],"lb":[],"ub":[]})");
  EXPECT_TRUE(has(e, "key 'n': must be >= 1")) << e;
  e = error_of(R"({"n":1,"m":0,"H":[2],"f":[1],"lb":[0],"ub":[1],"status":3})");
  EXPECT_TRUE(has(e, "key 'status': expected a string")) << e;
  e = error_of(good + "\n" + R"({"n":1,"m":0,"H":[2)");
  EXPECT_TRUE(has(e, "dump.jsonl:2: not valid JSON")) << e;
  e = error_of("[1,2]");
  EXPECT_TRUE(has(e, "dump.jsonl:1: expected a JSON object")) << e;
  EXPECT_THROW(read_qp_file("/nonexistent/qp.jsonl"), std::invalid_argument);
}

}  // namespace
}  // namespace fmpc::qp::test
