"""Shipped YAML configs, installed as package data (hypergoal._config)."""
