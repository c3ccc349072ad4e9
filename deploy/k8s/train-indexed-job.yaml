# A shopfloor training sweep as a Kubernetes Indexed Job (see docs/cluster.md, "Training
# sweeps"): pod i trains cell i of `shopfloor experiment FILE --list` (one arm x seed run) into
# its own run folder under /results/table2; `completions` must equal the number of cells
# (9 for experiments/table2.ron: 3 arms x 3 seeds; `shopfloor experiment FILE --list` prints them).
# Not run by the test suite (there is no cluster to run it on); the Slurm live test checks the
# same commands.
#
#   kubectl create configmap shopfloor-experiments --from-file=experiments/
#   kubectl apply -f deploy/k8s/train-indexed-job.yaml
#   kubectl wait --for=condition=complete job/shopfloor-train --timeout=24h
#   then, in a pod with the same volumes (a Job like eval-merge-job.yaml):
#   shopfloor experiment /experiments/table2.ron --collect --out /results/table2
#
# A pod that is retried resumes its run from the folder's last checkpoint.
apiVersion: batch/v1
kind: Job
metadata:
  name: shopfloor-train
  labels:
    app.kubernetes.io/name: shopfloor-train
spec:
  completionMode: Indexed
  completions: 9
  parallelism: 9
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: shopfloor-train
    spec:
      restartPolicy: Never
      containers:
        - name: train
          image: registry.example.com/shopfloor:0.1.0
          env:
            - name: EXPERIMENT
              value: /experiments/table2.ron
            - name: SHOPFLOOR_NO_PROGRESS
              value: "1"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec shopfloor experiment "$EXPERIMENT"
              --cell "$JOB_COMPLETION_INDEX"
              --out /results/table2
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              memory: 4Gi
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
