"""Training environments: the paper's MDP over the KCS model, single and batched
(``paper_mdp``), and the sea randomisation of its episodes (``sea``)."""
