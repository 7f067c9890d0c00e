// Parameter tables: the one list of type names, and the "one of these
// integers" type (IntChoice) as the registry validates it.
#include "plugin/param_validation.h"
#include "toonkit/params.h"

#include <gtest/gtest.h>

using namespace toonkit;

namespace {

std::vector<std::string> problems_of(const std::vector<ParamSpec>& specs, const nlohmann::json& object,
                                     Params* out = nullptr) {
    std::vector<std::string> problems;
    Params p = validate_params(specs, object, "style.json: edges[0]", problems);
    if (out) *out = p;
    return problems;
}

}  // namespace

TEST(Params, test01_every_type_has_one_name_that_reads_back) {
    ASSERT_EQ(param_types().size(), 10u);
    for (ParamType type : param_types()) {
        const std::optional<ParamType> back = param_type_named(to_string(type));
        ASSERT_TRUE(back.has_value()) << to_string(type);
        EXPECT_EQ(*back, type);
    }
    EXPECT_FALSE(param_type_named("integer").has_value());
    EXPECT_EQ(param_type_names_text(),
              "bool, int, float, string, enum, color, float list, ramp, path or int choice");
}

TEST(Params, test02_an_int_choice_takes_only_its_values) {
    const std::vector<ParamSpec> specs{param_int_choice("size", 3, {3, 5}, "kernel size")};
    EXPECT_EQ(specs[0].type, ParamType::IntChoice);
    Params p;
    EXPECT_TRUE(problems_of(specs, {{"size", 5}}, &p).empty());
    EXPECT_EQ(p.get_int("size"), 5);
    EXPECT_TRUE(problems_of(specs, nlohmann::json::object(), &p).empty());
    EXPECT_EQ(p.get_int("size"), 3);
    EXPECT_EQ(problems_of(specs, {{"size", 4}}),
              std::vector<std::string>{"style.json: edges[0].size: 4 is not one of 3, 5"});
    EXPECT_EQ(problems_of(specs, {{"size", "5"}}),
              std::vector<std::string>{"style.json: edges[0].size: expected one of 3, 5, got a string"});
    EXPECT_EQ(problems_of(specs, {{"size", 3.5}}),
              std::vector<std::string>{"style.json: edges[0].size: expected one of 3, 5, got a number"});
}

TEST(Params, test03_a_lower_bound_is_named_not_a_bare_bool) {
    const ParamSpec open = param_float("kp", 0.2, 0.0, 1.0, "threshold", LowerBound::Exclusive);
    const ParamSpec closed = param_float("kp", 0.2, 0.0, 1.0, "threshold");
    EXPECT_TRUE(open.min_exclusive);
    EXPECT_FALSE(closed.min_exclusive);
    EXPECT_EQ(problems_of({open}, {{"kp", 0.0}}),
              std::vector<std::string>{"style.json: edges[0].kp: 0 is out of range (0, 1]"});
    EXPECT_TRUE(problems_of({closed}, {{"kp", 0.0}}).empty());
}
