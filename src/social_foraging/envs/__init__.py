"""The foraging task as standard multi-agent environments (PettingZoo AEC and Parallel APIs, Gymnasium spaces).

``foraging_v0``: the paper's abstract event-driven task (the trainer's simulator, decisions taken by
the caller). ``physical_v0``: the same agents, spaces and rewards on the pymunk world, each decision
executed by the go-to-goal controller tick by tick. ``policies`` holds baselines and the paper's
learners driven through these environments; ``agent_comparison`` compares them on the same placements.
"""
