# Ray Serve config for `serve deploy deploy/ray/serve.yaml` (or `serve run deploy/ray/serve.yaml`).
# Two model replicas of one CPU each; for GPUs set num_gpus: 1 (and device: cuda) and raise num_replicas
# to the cluster's GPU count. Replicas beyond one ingress need database_url (PostgreSQL) and a shared
# data_dir, because jobs, graphs, idempotency keys and uploads must be visible to every replica.
proxy_location: EveryNode
http_options:
  host: 0.0.0.0
  port: 8000
applications:
  - name: graphwrit3r
    route_prefix: /
    import_path: graphwrit3r.server.serve_ray:build_app
    args:
      model_dir: null          # null = the bundled model
      device: null
      num_replicas: 2
      num_cpus: 1
      num_gpus: 0
      max_batch: 4             # @serve.batch max_batch_size on each model replica
      batch_wait_s: 0.02       # how long a replica waits to fill a batch
      threads: 1               # torch threads per replica
      settings:                # ServerSettings of the ingress (the FastAPI app)
        data_dir: /srv/graphwrit3r
        max_queue: 64          # uploads beyond it get 503 queue_full + Retry-After
        api_keys: []           # set keys: the Serve HTTP port itself is not authenticated
        # database_url: postgresql://graphwrit3r@db.internal/graphwrit3r
