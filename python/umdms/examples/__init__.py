"""Ready-made models; each is built with the public :class:`umdms.ModelBuilder`."""
from .cart_three_arms import (
    cart_three_arms,
    cart_three_arms_data,
    cart_three_arms_initial_configuration,
    cart_three_arms_relative,
    cart_three_arms_absolute,
    cart_three_arms_absolute_velocity,
    cart_three_arms_problem,
    cart_three_arms_trajectory,
)
from .five_bar import (
    FIVE_BAR_BETA,
    FiveBarParameters,
    five_bar,
    five_bar_configuration,
    five_bar_initial_configuration,
    five_bar_problem,
    five_bar_relative,
    five_bar_trajectory,
)

from .flexible_cart_arms import (
    flexible_cart_arms,
    flexible_cart_arms_data,
    flexible_cart_arms_initial_configuration,
    flexible_cart_arms_problem,
    flexible_cart_arms_trajectory,
)

__all__ = ["flexible_cart_arms", "flexible_cart_arms_data", "flexible_cart_arms_initial_configuration",
           "flexible_cart_arms_problem", "flexible_cart_arms_trajectory",
           "cart_three_arms", "cart_three_arms_data", "cart_three_arms_initial_configuration",
           "cart_three_arms_relative", "cart_three_arms_absolute", "cart_three_arms_absolute_velocity",
           "cart_three_arms_problem",
           "cart_three_arms_trajectory", "FIVE_BAR_BETA", "FiveBarParameters", "five_bar", "five_bar_configuration",
           "five_bar_initial_configuration", "five_bar_problem", "five_bar_relative", "five_bar_trajectory"]
