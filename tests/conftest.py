"""The suite's collection: the model template's own test (tests/fixtures/model_template) runs only in its
copies, under a real model name (tests/test_new_model.py)."""

collect_ignore_glob = ["fixtures/model_template/*"]
