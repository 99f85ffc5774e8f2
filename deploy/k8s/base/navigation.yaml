# rackscan-navigation: gRPC 50054, metrics 9154. Config: the image's /etc/rackscan/ copy of deploy/config/navigation.pbtxt.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: navigation
  labels: { app.kubernetes.io/name: navigation }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: navigation }
  template:
    metadata:
      labels: { app.kubernetes.io/name: navigation }
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      terminationGracePeriodSeconds: 15
      containers:
        - name: navigation
          image: rackscan-navigation:latest
          imagePullPolicy: IfNotPresent
          command: ["rackscan-navigation"]
          args: ["--config", "/etc/rackscan/navigation.pbtxt", "--listen", "0.0.0.0:50054", "--metrics", "0.0.0.0:9154"]
          ports:
            - { name: grpc, containerPort: 50054, protocol: TCP }
            - { name: metrics, containerPort: 9154, protocol: TCP }
          startupProbe:
            grpc: { port: 50054 }
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: { port: 50054 }
            periodSeconds: 5
          livenessProbe:
            grpc: { port: 50054 }
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: { cpu: 250m, memory: 512Mi }
            limits: { cpu: 1, memory: 2Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: tmp
          emptyDir: { medium: Memory, sizeLimit: 64Mi }
---
apiVersion: v1
kind: Service
metadata:
  name: navigation
  labels: { app.kubernetes.io/name: navigation }
spec:
  selector: { app.kubernetes.io/name: navigation }
  ports:
    - { name: grpc, port: 50054, targetPort: grpc, protocol: TCP, appProtocol: grpc }
    - { name: metrics, port: 9154, targetPort: metrics, protocol: TCP, appProtocol: http }
