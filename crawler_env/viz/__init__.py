"""What people look at: Rerun recordings of episodes (``recording``), GIFs of gaits
(``video``) and the paper's figures (``paper_figures``)."""
