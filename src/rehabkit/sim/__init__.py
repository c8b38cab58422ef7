"""Closed-loop simulation: a fixed-rate, zero-order-hold loop with the plant integrated between ticks."""
