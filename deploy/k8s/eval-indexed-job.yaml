# A shopfloor evaluation as a Kubernetes Indexed Job (see docs/cluster.md, "Shards"): pod i of
# `completions` runs shard i/N, where N must equal `completions` (set both, and SHARDS below).
# Results go to a ReadWriteMany volume, one folder per shard; a second Job merges them.
#
#   kubectl create configmap shopfloor-experiments --from-file=experiments/
#   kubectl apply -f deploy/k8s/eval-indexed-job.yaml
#   kubectl wait --for=condition=complete job/shopfloor-eval --timeout=2h
#   kubectl apply -f deploy/k8s/eval-merge-job.yaml
#
# A pod that is retried (backoff, eviction) continues its shard's folder with --resume.
apiVersion: batch/v1
kind: Job
metadata:
  name: shopfloor-eval
  labels:
    app.kubernetes.io/name: shopfloor-eval
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: shopfloor-eval
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          # An image with the release binary at /usr/local/bin/shopfloor
          # (e.g. `cargo build --release` copied onto debian:bookworm-slim).
          image: registry.example.com/shopfloor:0.1.0
          env:
            - name: SHARDS
              value: "8"
            - name: EXPERIMENT
              value: /experiments/baselines.ron
            - name: SHOPFLOOR_NO_PROGRESS
              value: "1"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec shopfloor eval "$EXPERIMENT"
              --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              --jobs 2
              --out "/results/shard-$JOB_COMPLETION_INDEX"
              --resume --no-plots
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: results
              mountPath: /results
            - name: experiments
              mountPath: /experiments
              readOnly: true
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: shopfloor-results
        - name: experiments
          configMap:
            name: shopfloor-experiments
