"""Tests of the building search: connectivity, travel, the planner, beliefs, the plan and its evaluation."""
