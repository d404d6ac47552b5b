"""Simple controllers written only against the papers' contracts (``core.contract``): the
manual's examples of a user's controller in the papers' experiments, and the baselines a
paper's controller is compared with (``drake-flight compare``)."""
