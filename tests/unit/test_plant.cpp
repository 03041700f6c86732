// The ODE testbed's own bookkeeping: what ODE itself reports during a run is
// counted for that run (and shown with its report), not printed raw.
#include <gtest/gtest.h>
#include <ode/ode.h>

#include "params.hpp"
#include "plant.hpp"

namespace tandem {

TEST(Plant, CountsOdesOwnMessagesPerRunAndKeepsTheFirst)
{
    Params p;
    {
        Plant a(p);
        EXPECT_EQ(a.solver_messages(), 0);
        dMessage(3, "LCP internal error, s <= %d (s=%.4e)", 0, 0.0);  // as ODE's LCP solver words it
        dMessage(3, "a second one");
        EXPECT_EQ(a.solver_messages(), 2);
        EXPECT_EQ(a.first_solver_message(), "ODE message 3: LCP internal error, s <= 0 (s=0.0000e+00)");
    }
    Plant b(p);  // the next run starts from none
    EXPECT_EQ(b.solver_messages(), 0);
    EXPECT_EQ(b.first_solver_message(), "");
}

}  // namespace tandem
