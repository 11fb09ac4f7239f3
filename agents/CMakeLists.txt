# Agent plugins and the learning core (owner: agents helper). Placeholder.
