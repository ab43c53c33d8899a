"""One runnable script per question (see each file's header); shared parts in _common."""
