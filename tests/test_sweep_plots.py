"""The sweep plots' cell names: the values that tell the cells apart, not their ids."""

from __future__ import annotations

from swarm.sweep.plots import labels


def test_plot_labels_name_cells_by_the_values_that_differ():
    cells = [{"values": {"link.loss_probability": 0.1, "wind.steady": [-2.0, 0.0, 0.0],
                         "agents.k": 0.2}},
             {"values": {"link.loss_probability": 0.3, "wind.steady": [0.0, 0.0, 0.0],
                         "agents.k": 0.2}}]
    assert labels(cells) == ["loss_probability = 0.1\nsteady = [-2,0,0]",
                             "loss_probability = 0.3\nsteady = [0,0,0]"]
    assert labels([{"values": {}}]) == ["base"]
