"""The paper as data: what it reports (published numbers), named readings of its model (the printed
equations and the alternatives of MODEL.md), and its one-at-a-time parametric study with its trends."""
