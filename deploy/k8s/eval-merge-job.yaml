# Merges the shard folders written by eval-indexed-job.yaml into /results/merged
# (run it once that Job is complete; see docs/cluster.md, "Shards").
apiVersion: batch/v1
kind: Job
metadata:
  name: shopfloor-merge
  labels:
    app.kubernetes.io/name: shopfloor-merge
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: shopfloor-merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/shopfloor:0.1.0
          env:
            - name: SHOPFLOOR_NO_PROGRESS
              value: "1"
          command: ["/bin/sh", "-c"]
          args:
            - exec shopfloor merge /results/shard-* --out /results/merged --jobs 2
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: results
              mountPath: /results
            # The experiment's folder, for arms whose checkpoints have relative paths.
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
