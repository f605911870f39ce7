"""The paper's numbers and readings of its model, the paper-reproduction report, trends and figures."""
