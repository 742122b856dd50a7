"""The IRL node graph: shared soccer IRL definitions, the demo orchestrator and its plots."""
