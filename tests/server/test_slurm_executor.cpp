// What the Slurm executor reads from Slurm, without a cluster (test_daemon_slurm has one).
#include "slurm_executor.hpp"

#include <gtest/gtest.h>

namespace magalign {
namespace {

TEST(SlurmExecutor, EachStateHasItsFate) {
  for (const char* s : {"PENDING", "REQUEUED", "REQUEUE_HOLD", "RESV_DEL_HOLD"}) EXPECT_EQ(slurm_fate(s), SlurmFate::waiting) << s;
  for (const char* s : {"RUNNING", "COMPLETING", "CONFIGURING", "SUSPENDED"}) EXPECT_EQ(slurm_fate(s), SlurmFate::running) << s;
  for (const char* s : {"COMPLETED", "FAILED", "OUT_OF_MEMORY", "DEADLINE"}) EXPECT_EQ(slurm_fate(s), SlurmFate::ended) << s;
  EXPECT_EQ(slurm_fate("CANCELLED"), SlurmFate::cancelled);
  for (const char* s : {"TIMEOUT", "NODE_FAIL", "PREEMPTED", "BOOT_FAIL"}) EXPECT_EQ(slurm_fate(s), SlurmFate::lost) << s;
}

TEST(SlurmExecutor, SqueueLinesAreReadAndOthersSkipped) {
  const auto states = parse_squeue("12|RUNNING|None\n13|PENDING|Dependency\n14_2|RUNNING|None\ngarbage\n15|NODE_FAIL|NodeDown");
  ASSERT_EQ(states.size(), 3u);
  EXPECT_EQ(states.at(12), (SlurmJobState{"RUNNING", "None"}));
  EXPECT_EQ(states.at(13), (SlurmJobState{"PENDING", "Dependency"}));
  EXPECT_EQ(states.at(15), (SlurmJobState{"NODE_FAIL", "NodeDown"}));
  EXPECT_TRUE(parse_squeue("").empty());
}

TEST(SlurmExecutor, TheJobNameCarriesTheIdAndOwner) {
  EXPECT_EQ(slurm_job_name(12, std::string("alice")), "magalign-12-alice");
  EXPECT_EQ(slurm_job_name(7, std::nullopt), "magalign-7");
}

}  // namespace
}  // namespace magalign
