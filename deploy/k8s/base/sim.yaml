# rackscan-sim: the simulated AGV, a gRPC client of sensing and navigation (no server, so no Service and no
# gRPC probe; its liveness is its process).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: sim
  labels: { app.kubernetes.io/name: sim }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: sim }
  template:
    metadata:
      labels: { app.kubernetes.io/name: sim }
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      terminationGracePeriodSeconds: 15
      containers:
        - name: sim
          image: rackscan-sim:latest
          imagePullPolicy: IfNotPresent
          args: ["--warehouse", "medium", "--vehicles", "1", "--seed", "1"]
          livenessProbe:
            exec: { command: ["/bin/sh", "-c", "kill -0 1"] }
            periodSeconds: 10
          resources:
            requests: { cpu: 500m, memory: 256Mi }
            limits: { cpu: "1", memory: 1Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
